#include "driver/model/fast_step.h"

#include <cmath>

#include "driver/kernels/cpu_gemm.h"
#include "driver/kernels/train_attention.h"

namespace navidrive::driver {

namespace {

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

int Threads() { return std::max(1, torch::get_num_threads()); }

const uint16_t* Bits(const torch::Tensor& t) { return reinterpret_cast<const uint16_t*>(t.data_ptr<at::BFloat16>()); }

// c [M, N] = op(a) op(b) + beta c over contiguous tensors, both float or both bfloat16 (the
// caller has checked oneDNN).
void Product(bool ta, bool tb, const torch::Tensor& a, const torch::Tensor& b, float beta, torch::Tensor& c) {
  const int64_t M = c.size(0), N = c.size(1), K = ta ? a.size(0) : a.size(1);
  bool ok = false;
  if (a.scalar_type() == torch::kBFloat16) {
    ok = CpuGemmBf16({ta, tb, M, N, K, 1.0f, Bits(a), a.size(1), Bits(b), b.size(1), beta, c.data_ptr<float>(), N,
                      Threads()});
  } else {
    ok = CpuGemm({ta, tb, M, N, K, 1.0f, a.data_ptr<float>(), a.size(1), b.data_ptr<float>(), b.size(1), beta,
                  c.data_ptr<float>(), N, Threads()});
  }
  TORCH_CHECK(ok, "oneDNN's product failed on a ", M, " x ", N, " x ", K, " product");
}

// A contiguous float tensor as bfloat16 (its products' operand), or itself for float products.
torch::Tensor Operand(const torch::Tensor& x, Products p) {
  if (p == Products::kFloat) return x;
  auto out = torch::empty(x.sizes(), x.options().dtype(torch::kBFloat16));
  ToBf16(x.data_ptr<float>(), x.numel(), reinterpret_cast<uint16_t*>(out.data_ptr<at::BFloat16>()));
  return out;
}

// y = x w^T (+ b): x2 [M, in], w [out, in], contiguous operands of one type.
torch::Tensor LinearForward(const torch::Tensor& x2, const torch::Tensor& w, const torch::Tensor* b) {
  const int64_t M = x2.size(0), N = w.size(0);
  auto y = b != nullptr ? b->expand({M, N}).contiguous() : torch::empty({M, N}, x2.options().dtype(torch::kFloat));
  Product(false, true, x2, w, b != nullptr ? 1.0f : 0.0f, y);
  return y;
}

std::vector<int64_t> WithLast(const torch::Tensor& t, int64_t last) {
  std::vector<int64_t> shape = t.sizes().vec();
  shape.back() = last;
  return shape;
}

// The forward's operands, kept for the backward: x2 and w as the products take them.
// Returns x2 w^T (+ b).
torch::Tensor SaveOperands(AutogradContext* ctx, const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor* b,
                           Products p) {
  auto x2 = Operand(x.contiguous().view({-1, w.size(1)}), p);
  auto wc = Operand(w.contiguous(), p);
  ctx->save_for_backward({x2, wc});
  ctx->saved_data["bf16"] = p == Products::kBf16;
  return LinearForward(x2, wc, b);
}

// dx = g w, dw = g^T x over the saved x2, w (g in their type).
variable_list LinearBackward(AutogradContext* ctx, const torch::Tensor& grad, torch::Tensor* g2) {
  const auto saved = ctx->get_saved_variables();
  const torch::Tensor &x2 = saved[0], &w = saved[1];
  *g2 = grad.contiguous().view({-1, w.size(0)});
  const auto g = Operand(*g2, ctx->saved_data["bf16"].toBool() ? Products::kBf16 : Products::kFloat);
  auto dx = torch::empty(x2.sizes(), grad.options()), dw = torch::empty(w.sizes(), grad.options());
  Product(false, false, g, w, 0.0f, dx);
  Product(true, false, g, x2, 0.0f, dw);
  return {dx.view(WithLast(grad, w.size(1))), dw};
}

struct LinearFunction : torch::autograd::Function<LinearFunction> {
  static torch::Tensor forward(AutogradContext* ctx, const torch::Tensor& x, const torch::Tensor& w,
                               const torch::Tensor& b, bool bf16) {
    return SaveOperands(ctx, x, w, &b, bf16 ? Products::kBf16 : Products::kFloat).view(WithLast(x, w.size(0)));
  }
  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    torch::Tensor g2;
    variable_list out = LinearBackward(ctx, grads[0], &g2);
    out.push_back(g2.sum(0));
    out.push_back(torch::Tensor());
    return out;
  }
};

// The same without a bias (the LM head, tied to the token embedding).
struct ProductFunction : torch::autograd::Function<ProductFunction> {
  static torch::Tensor forward(AutogradContext* ctx, const torch::Tensor& x, const torch::Tensor& w, bool bf16) {
    return SaveOperands(ctx, x, w, nullptr, bf16 ? Products::kBf16 : Products::kFloat).view(WithLast(x, w.size(0)));
  }
  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    torch::Tensor g2;
    variable_list out = LinearBackward(ctx, grads[0], &g2);
    out.push_back(torch::Tensor());
    return out;
  }
};

TrainAttentionShape ShapeOf(const torch::Tensor& qkv, const std::vector<int64_t>& pad,
                            const std::vector<int64_t>& first, int64_t n_heads) {
  TrainAttentionShape s;
  s.B = qkv.size(0), s.T = qkv.size(1), s.D = qkv.size(2) / 3, s.H = n_heads;
  s.scale = static_cast<float>(1.0 / std::sqrt(static_cast<double>(s.D / s.H)));
  s.pad = pad;
  s.first = first;
  s.threads = Threads();
  return s;
}

struct AttentionFunction : torch::autograd::Function<AttentionFunction> {
  static torch::Tensor forward(AutogradContext* ctx, const torch::Tensor& qkv_in, std::vector<int64_t> pad,
                               std::vector<int64_t> first, int64_t n_heads) {
    auto qkv = qkv_in.contiguous();
    const TrainAttentionShape s = ShapeOf(qkv, pad, first, n_heads);
    auto y = torch::empty({s.B, s.T, s.D}, qkv.options());
    TORCH_CHECK(CausalAttentionForward(s, qkv.data_ptr<float>(), y.data_ptr<float>()),
                "the fast attention's oneDNN product failed");
    ctx->save_for_backward({qkv});
    ctx->saved_data["pad"] = torch::IValue(pad);
    ctx->saved_data["first"] = torch::IValue(first);
    ctx->saved_data["heads"] = n_heads;
    return y;
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const torch::Tensor& qkv = saved[0];
    const std::vector<int64_t> pad = ctx->saved_data["pad"].toIntVector();
    const std::vector<int64_t> first = ctx->saved_data["first"].toIntVector();
    const TrainAttentionShape s = ShapeOf(qkv, pad, first, ctx->saved_data["heads"].toInt());
    auto dy = grads[0].contiguous();
    auto dqkv = torch::empty_like(qkv);
    TORCH_CHECK(CausalAttentionBackward(s, qkv.data_ptr<float>(), dy.data_ptr<float>(), dqkv.data_ptr<float>()),
                "the fast attention's oneDNN product failed");
    return {dqkv, torch::Tensor(), torch::Tensor(), torch::Tensor()};
  }
};

}  // namespace

bool FastStepApplies(const torch::Tensor& x) {
  return x.is_cpu() && x.scalar_type() == torch::kFloat && HaveCpuGemm();
}

torch::Tensor FastLinear(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b, Products p) {
  const bool bf16 = p == Products::kBf16;
  return b.defined() ? LinearFunction::apply(x, w, b, bf16) : ProductFunction::apply(x, w, bf16);
}

torch::Tensor FastCausalAttention(const torch::Tensor& qkv, const std::vector<int64_t>& pad, int64_t n_heads,
                                  const std::vector<int64_t>& first) {
  return AttentionFunction::apply(qkv, pad, first, n_heads);
}

std::vector<int64_t> LeftPadding(const torch::Tensor& key_valid) {
  auto v = key_valid.to(torch::kCPU, torch::kBool).contiguous();
  const int64_t B = v.size(0), T = v.size(1);
  const bool* p = v.data_ptr<bool>();
  std::vector<int64_t> pad(B);
  for (int64_t b = 0; b < B; ++b) {
    int64_t j = 0;
    while (j < T && !p[b * T + j]) ++j;
    pad[b] = j;
    for (; j < T; ++j) {
      if (!p[b * T + j]) return {};
    }
  }
  return pad;
}

}  // namespace navidrive::driver
