#include <algorithm>

#include "driver/model/batch.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace navidrive::driver {

Result<torch::Tensor> LoadImage(const std::string& path, const ModelConfig& c) {
  cv::Mat img = cv::imread(path, cv::IMREAD_COLOR);
  if (img.empty()) return Status::NotFound("cannot read image {}", path);
  cv::Mat resized, rgb;
  cv::resize(img, resized, cv::Size(c.image_w, c.image_h), 0, 0, cv::INTER_AREA);
  cv::cvtColor(resized, rgb, cv::COLOR_BGR2RGB);
  auto t = torch::from_blob(rgb.data, {c.image_h, c.image_w, 3}, torch::kUInt8).clone();
  return t.permute({2, 0, 1}).to(torch::kFloat32).div(255.0).sub(0.5);
}

Result<std::vector<torch::Tensor>> LoadImages(const std::vector<Example>& examples, const ModelConfig& c, size_t begin,
                                              size_t end) {
  end = std::min(end, examples.size());
  std::vector<torch::Tensor> out;
  out.reserve(end - std::min(begin, end));
  for (size_t i = begin; i < end; ++i) {
    auto t = LoadImage(examples[i].image_path, c);
    if (!t.ok()) return t.status().WithContext("token " + examples[i].token);
    out.push_back(std::move(t).value());
  }
  return out;
}

torch::Tensor EgoFeatures(const std::vector<Example>& ex, bool with_command) {
  std::vector<float> f;
  f.reserve(ex.size() * kNumEgoFeatures);
  for (const Example& e : ex) {
    for (int i = 0; i < kNumEgoFeatures; ++i) {
      f.push_back(i >= kCommandFeatureBegin && !with_command ? 0.0f : static_cast<float>(e.ego[i]));
    }
  }
  return torch::from_blob(f.data(), {static_cast<int64_t>(ex.size()), kNumEgoFeatures}, torch::kFloat32).clone();
}

std::vector<const Encoded*> RowPointers(const std::vector<Encoded>& rows, size_t begin, size_t end) {
  std::vector<const Encoded*> out;
  for (size_t i = begin; i < std::min(end, rows.size()); ++i) out.push_back(&rows[i]);
  return out;
}

namespace {

// The host-side arrays of a batch, row-major [B, T].
struct HostBatch {
  int64_t B = 0, T = 0;
  std::vector<int64_t> ids, pos;
  std::vector<uint8_t> valid, vis, ego;
  std::vector<int64_t> target_index, targets, target_first;
};

// Row i, left-padded to T; with targets, the hidden state at position p predicts ids[p + 1].
void FillRow(const Encoded& r, int64_t i, bool with_targets, HostBatch* h) {
  const int64_t T = h->T, n = static_cast<int64_t>(r.ids.size()), pad = T - n;
  for (int64_t j = 0; j < n; ++j) {
    const int64_t at = i * T + pad + j;
    h->ids[at] = r.ids[j];
    h->pos[at] = j;
    h->valid[at] = 1;
    if (r.visual_begin >= 0 && j >= r.visual_begin && j < r.visual_begin + kVisualTokens) h->vis[at] = 1;
    if (r.ego_begin >= 0 && j >= r.ego_begin && j < r.ego_end) h->ego[at] = 1;
  }
  if (!with_targets) return;
  h->target_first.push_back(r.target_begin - 1);
  for (int64_t j = r.target_begin; j < n; ++j) {
    h->target_index.push_back(i * T + pad + j - 1);
    h->targets.push_back(r.ids[j]);
  }
}

torch::Tensor LongTensor(std::vector<int64_t>& v, std::vector<int64_t> shape) {
  return torch::from_blob(v.data(), shape, torch::TensorOptions().dtype(torch::kLong)).clone();
}

torch::Tensor BoolTensor(std::vector<uint8_t>& v, int64_t B, int64_t T) {
  return torch::from_blob(v.data(), {B, T}, torch::kUInt8).clone().to(torch::kBool);
}

void SetPrefix(const std::vector<const Encoded*>& rows, const PrefixInputs& inputs, HostBatch* h, Batch* b) {
  if (inputs.images != nullptr) {
    b->prefix.is_visual = BoolTensor(h->vis, h->B, h->T);
    std::vector<torch::Tensor> imgs;
    for (const Encoded* r : rows) imgs.push_back((*inputs.images)[r->example]);
    b->prefix.images = torch::stack(imgs);
  }
  if (inputs.ego != nullptr && rows[0]->ego_begin >= 0) {
    b->prefix.is_ego = BoolTensor(h->ego, h->B, h->T);
    std::vector<int64_t> idx;
    for (const Encoded* r : rows) idx.push_back(r->example);
    b->prefix.ego = inputs.ego->index_select(0, LongTensor(idx, {h->B}));
  }
}

}  // namespace

Batch MakeBatch(const std::vector<const Encoded*>& rows, const PrefixInputs& inputs, bool with_targets) {
  HostBatch h;
  h.B = static_cast<int64_t>(rows.size());
  for (const Encoded* r : rows) h.T = std::max<int64_t>(h.T, static_cast<int64_t>(r->ids.size()));
  h.ids.assign(h.B * h.T, Tokenizer::kPad);
  h.pos.assign(h.B * h.T, 0);
  for (auto* v : {&h.valid, &h.vis, &h.ego}) v->assign(h.B * h.T, 0);
  Batch b;
  for (int64_t i = 0; i < h.B; ++i) {
    FillRow(*rows[i], i, with_targets, &h);
    b.tokens += static_cast<int64_t>(rows[i]->ids.size());
  }
  b.ids = LongTensor(h.ids, {h.B, h.T});
  b.pos = LongTensor(h.pos, {h.B, h.T});
  b.valid = BoolTensor(h.valid, h.B, h.T);
  SetPrefix(rows, inputs, &h, &b);
  if (with_targets) {
    b.target_index = LongTensor(h.target_index, {static_cast<int64_t>(h.target_index.size())});
    b.targets = LongTensor(h.targets, {static_cast<int64_t>(h.targets.size())});
    b.target_tokens = static_cast<int64_t>(h.targets.size());
    b.target_first = h.target_first;
  }
  return b;
}

void ToDevice(Batch* b, torch::Device d) {
  for (torch::Tensor* t : {&b->ids, &b->pos, &b->valid, &b->prefix.is_visual, &b->prefix.images, &b->prefix.is_ego,
                          &b->prefix.ego, &b->targets, &b->target_index}) {
    if (t->defined()) *t = t->to(d);
  }
}

}  // namespace navidrive::driver
