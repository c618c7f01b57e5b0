// What eval-l2 import reads from a planner's file before it meets the clips: rows of candidates.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "eval/planner_import.h"
#include "util/status.h"

namespace navidrive::eval {

struct PlannerRow {
  std::string token;
  int64_t line = 0;                             // 1-based line of the file (a CSV row's first line)
  std::vector<std::vector<double>> candidates;  // each x0, y0, x1, y1, ... (2 x the waypoint count)
  std::vector<double> scores;                   // empty, or one per candidate
};

// Parse a whole file; errors name the file and line. Candidate and waypoint counts are checked
// to agree across rows, and to be 6 or 12 waypoints.
Result<std::vector<PlannerRow>> ReadPlannerJsonl(const std::string& path);
Result<std::vector<PlannerRow>> ReadPlannerCsv(const std::string& path);

}  // namespace navidrive::eval
