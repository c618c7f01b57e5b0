// The planner layouts eval-l2 import reads (planner_import.h): JSON Lines and long-format CSV.
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "eval/internal/planner_rows.h"
#include "eval/metrics.h"

namespace navidrive::eval {

namespace {

using nlohmann::json;

// The counts every row must share, set by the first row.
struct Shape {
  int k = 0, waypoints = 0;
  int64_t first_line = 0;
  Status Check(const PlannerRow& r, const std::string& path) {
    const int n = static_cast<int>(r.candidates.front().size() / 2);
    if (n != kNumFuture && n != kShortHorizonWaypoints) {
      return Status::InvalidData("{}:{}: token {}: {} waypoints; expected 12 (6 s at 2 Hz) or 6 (3 s)", path, r.line,
                                 r.token, n);
    }
    for (size_t c = 0; c < r.candidates.size(); ++c) {
      if (r.candidates[c].size() != r.candidates.front().size()) {
        return Status::InvalidData("{}:{}: token {}: candidate {} has {} waypoints, candidate 0 has {}", path, r.line,
                                   r.token, c, r.candidates[c].size() / 2, n);
      }
    }
    if (!r.scores.empty() && r.scores.size() != r.candidates.size()) {
      return Status::InvalidData("{}:{}: token {}: {} scores for {} candidates", path, r.line, r.token, r.scores.size(),
                                 r.candidates.size());
    }
    if (k == 0) {
      k = static_cast<int>(r.candidates.size()), waypoints = n, first_line = r.line;
      return Status::Ok();
    }
    if (n != waypoints) {
      return Status::InvalidData("{}:{}: token {}: {} waypoints, but line {} has {}", path, r.line, r.token, n,
                                 first_line, waypoints);
    }
    if (static_cast<int>(r.candidates.size()) != k) {
      return Status::InvalidData("{}:{}: token {}: {} candidates, but line {} has {}", path, r.line, r.token,
                                 r.candidates.size(), first_line, k);
    }
    return Status::Ok();
  }
};

// One trajectory [[x, y, ...], ...] into x0, y0, x1, y1, ...; false when it is not one.
bool ParsePoints(const json& j, std::vector<double>* out) {
  if (!j.is_array() || j.empty()) return false;
  for (const json& p : j) {
    if (!p.is_array() || p.size() < 2 || !p[0].is_number() || !p[1].is_number()) return false;
    out->push_back(p[0].get<double>());
    out->push_back(p[1].get<double>());
  }
  return true;
}

Status ParseJsonRow(const json& j, const std::string& where, PlannerRow* r) {
  if (!j.is_object()) return Status::InvalidData("{}: not a JSON object", where);
  const char* token_key = j.contains("token") ? "token" : j.contains("sample_token") ? "sample_token" : nullptr;
  if (!token_key || !j[token_key].is_string() || j[token_key].get<std::string>().empty()) {
    return Status::InvalidData("{}: no \"token\" (or \"sample_token\") string", where);
  }
  r->token = j[token_key].get<std::string>();
  const json* wp = nullptr;
  for (const char* key : {"waypoints", "trajectory", "trajectories"}) {
    if (j.contains(key)) wp = &j[key];
  }
  if (!wp) return Status::InvalidData("{}: token {}: no \"waypoints\", \"trajectory\" or \"trajectories\"", where, r->token);
  // [[x, y], ...] is one candidate, [[[x, y], ...], ...] K of them.
  const bool one = wp->is_array() && !wp->empty() && (*wp)[0].is_array() && !(*wp)[0].empty() && (*wp)[0][0].is_number();
  for (const json& cand : one ? json::array({*wp}) : *wp) {
    r->candidates.emplace_back();
    if (!ParsePoints(cand, &r->candidates.back())) {
      return Status::InvalidData("{}: token {}: candidate {} is not a list of [x, y] points", where, r->token,
                                 r->candidates.size() - 1);
    }
  }
  if (r->candidates.empty()) return Status::InvalidData("{}: token {}: no candidate", where, r->token);
  if (j.contains("scores")) {
    if (!j["scores"].is_array()) return Status::InvalidData("{}: token {}: \"scores\" is not a list", where, r->token);
    for (const json& s : j["scores"]) {
      if (!s.is_number()) return Status::InvalidData("{}: token {}: a score is not a number", where, r->token);
      r->scores.push_back(s.get<double>());
    }
  }
  return Status::Ok();
}

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) cells.push_back(cell);
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  for (std::string& c : cells) {
    while (!c.empty() && (c.back() == ' ' || c.back() == '\r')) c.pop_back();
    while (!c.empty() && c.front() == ' ') c.erase(c.begin());
  }
  return cells;
}

}  // namespace

Result<std::vector<PlannerRow>> ReadPlannerJsonl(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::IOError("{}: cannot read", path);
  std::vector<PlannerRow> rows;
  Shape shape;
  std::string line;
  for (int64_t number = 1; std::getline(in, line); ++number) {
    if (number == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);  // a UTF-8 BOM
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    const std::string where = fmt::format("{}:{}", path, number);
    json j = json::parse(line, nullptr, false);
    if (j.is_discarded()) return Status::InvalidData("{}: not one JSON object (a line holds one record)", where);
    PlannerRow r;
    r.line = number;
    NAVI_RETURN_IF_ERROR(ParseJsonRow(j, where, &r));
    NAVI_RETURN_IF_ERROR(shape.Check(r, path));
    rows.push_back(std::move(r));
  }
  if (rows.empty()) return Status::InvalidData("{}: no prediction line", path);
  return rows;
}

Result<std::vector<PlannerRow>> ReadPlannerCsv(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::IOError("{}: cannot read", path);
  std::string line;
  if (!std::getline(in, line)) return Status::InvalidData("{}: empty file", path);
  if (line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);
  const std::vector<std::string> header = SplitCsv(line);
  std::map<std::string, int> col;
  for (size_t i = 0; i < header.size(); ++i) col[header[i]] = static_cast<int>(i);
  for (const char* need : {"token", "step", "x", "y"}) {
    if (!col.count(need)) return Status::InvalidData("{}:1: the header has no '{}' column (token, step, x, y[, candidate, score])", path, need);
  }
  std::vector<PlannerRow> rows;
  std::map<std::string, size_t> row_of;
  for (int64_t number = 2; std::getline(in, line); ++number) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::vector<std::string> cells = SplitCsv(line);
    const std::string where = fmt::format("{}:{}", path, number);
    if (cells.size() != header.size()) {
      return Status::InvalidData("{}: {} cells, the header has {}", where, cells.size(), header.size());
    }
    auto number_of = [&](const char* name, double* v) -> Status {
      const std::string& s = cells[col.at(name)];
      char* end = nullptr;
      *v = std::strtod(s.c_str(), &end);
      if (s.empty() || *end != '\0') return Status::InvalidData("{}: {} '{}' is not a number", where, name, s);
      return Status::Ok();
    };
    double step = 0, x = 0, y = 0, cand = 0, score = NAN;
    NAVI_RETURN_IF_ERROR(number_of("step", &step));
    NAVI_RETURN_IF_ERROR(number_of("x", &x));
    NAVI_RETURN_IF_ERROR(number_of("y", &y));
    if (col.count("candidate")) NAVI_RETURN_IF_ERROR(number_of("candidate", &cand));
    if (col.count("score")) NAVI_RETURN_IF_ERROR(number_of("score", &score));
    const std::string& token = cells[col.at("token")];
    if (token.empty()) return Status::InvalidData("{}: empty token", where);
    auto [it, added] = row_of.emplace(token, rows.size());
    if (added) rows.push_back({token, number, {}, {}});
    PlannerRow& r = rows[it->second];
    const size_t c = static_cast<size_t>(cand);
    if (cand < 0 || cand != std::floor(cand) || c > r.candidates.size()) {
      return Status::InvalidData("{}: token {}: candidate {} out of order (candidates count 0, 1, ...)", where, token, cand);
    }
    if (c == r.candidates.size()) {
      r.candidates.emplace_back();
      if (!std::isnan(score)) r.scores.push_back(score);
    }
    std::vector<double>& points = r.candidates[c];
    if (step != static_cast<double>(points.size() / 2 + 1)) {
      return Status::InvalidData("{}: token {}: candidate {}: step {}, expected {} (steps count 1, 2, ... in order)",
                                 where, token, c, step, points.size() / 2 + 1);
    }
    points.push_back(x);
    points.push_back(y);
  }
  if (rows.empty()) return Status::InvalidData("{}: no prediction row", path);
  Shape shape;
  for (const PlannerRow& r : rows) NAVI_RETURN_IF_ERROR(shape.Check(r, path));
  return rows;
}

}  // namespace navidrive::eval
