// The stacked variant of the consistent fit: every LM iteration of all windows at once, as one
// block-diagonal system factorized by CHOLMOD. See the solver note in fit.cc for why the
// per-window dense solve is the default.
#include <cholmod.h>

#include <memory>
#include <vector>

#include "action/fit.h"

namespace navidrive::action {
namespace {

constexpr int kB = 2 * kNumFuture;  // unknowns per window

struct CholmodSession {
  cholmod_common common;
  CholmodSession() {
    cholmod_start(&common);
    common.print = 0;
  }
  ~CholmodSession() { cholmod_finish(&common); }
  CholmodSession(const CholmodSession&) = delete;
  CholmodSession& operator=(const CholmodSession&) = delete;
};

// The upper triangle of a block diagonal of kB × kB blocks, column-compressed; the pattern never
// changes, so the symbolic analysis is done once and only the numeric factorization repeats.
cholmod_sparse* AllocateBlockDiagonal(int num_windows, cholmod_common* cc) {
  const int n = num_windows * kB;
  const size_t nnz = static_cast<size_t>(num_windows) * kB * (kB + 1) / 2;
  cholmod_sparse* a = cholmod_allocate_sparse(n, n, nnz, /*sorted=*/1, /*packed=*/1, /*stype=*/1, CHOLMOD_REAL, cc);
  auto* col_ptr = static_cast<int*>(a->p);
  auto* row_idx = static_cast<int*>(a->i);
  int pos = 0;
  for (int w = 0; w < num_windows; ++w) {
    for (int c = 0; c < kB; ++c) {
      col_ptr[w * kB + c] = pos;
      for (int r = 0; r <= c; ++r) row_idx[pos++] = w * kB + r;
    }
  }
  col_ptr[n] = pos;
  return a;
}

// Writes each active window's damped normal equations into its block and −g into rhs (identity
// and 0 for converged windows, so their step is 0); false when no window is active.
bool AssembleBlocks(std::vector<ConsistentProblem>& problems, const std::vector<char>& active, cholmod_sparse* a,
                    cholmod_dense* rhs) {
  auto* values = static_cast<double*>(a->x);
  auto* rhs_values = static_cast<double*>(rhs->x);
  NormalMatrix h;
  ControlVector g;
  bool any_active = false;
  for (size_t w = 0; w < problems.size(); ++w) {
    if (active[w]) {
      problems[w].Linearize(&h, &g);
      any_active = true;
    } else {
      h.setIdentity();
      g.setZero();
    }
    double* block = values + w * kB * (kB + 1) / 2;
    for (int c = 0, pos = 0; c < kB; ++c) {
      for (int r = 0; r <= c; ++r) block[pos++] = h(r, c);
    }
    for (int r = 0; r < kB; ++r) rhs_values[w * kB + r] = -g(r);
  }
  return any_active;
}

// One factorization and solve of the whole stack, then each active window tries its step.
void StepActive(std::vector<ConsistentProblem>& problems, std::vector<char>& active, cholmod_sparse* a,
                cholmod_factor* factor, cholmod_dense* rhs, cholmod_common* cc) {
  cholmod_factorize(a, factor, cc);
  cholmod_dense* step = cholmod_solve(CHOLMOD_A, factor, rhs, cc);
  const auto* step_values = static_cast<const double*>(step->x);
  for (size_t w = 0; w < problems.size(); ++w) {
    if (!active[w]) continue;
    const ControlVector s = Eigen::Map<const ControlVector>(step_values + w * kB);
    if (problems[w].TryStep(s)) active[w] = 0;
  }
  cholmod_free_dense(&step, cc);
}

}  // namespace

std::vector<FitResult> FitConsistentStackedCholmod(std::span<const FitInput> inputs,
                                                   const ConsistentFitOptions& options) {
  std::vector<FitResult> results(inputs.size());
  std::vector<int> valid;  // indices of inputs that can be fitted
  std::vector<ConsistentProblem> problems;
  for (size_t i = 0; i < inputs.size(); ++i) {
    if (std::string why = ValidateFitInput(inputs[i]); !why.empty()) {
      results[i].status = FitStatus::kInvalidInput;
      results[i].detail = std::move(why);
      continue;
    }
    valid.push_back(static_cast<int>(i));
    problems.emplace_back(inputs[i], options);
  }
  const int num_windows = static_cast<int>(problems.size());
  if (num_windows == 0) return results;

  CholmodSession session;
  cholmod_common* cc = &session.common;
  cholmod_sparse* a = AllocateBlockDiagonal(num_windows, cc);
  cholmod_dense* rhs = cholmod_zeros(num_windows * kB, 1, CHOLMOD_REAL, cc);
  cholmod_factor* factor = cholmod_analyze(a, cc);
  std::vector<char> active(num_windows, 1);
  for (int iter = 0; iter < options.max_iterations; ++iter) {
    if (!AssembleBlocks(problems, active, a, rhs)) break;
    StepActive(problems, active, a, factor, rhs, cc);
  }
  cholmod_free_factor(&factor, cc);
  cholmod_free_dense(&rhs, cc);
  cholmod_free_sparse(&a, cc);

  for (int w = 0; w < num_windows; ++w) results[valid[w]] = problems[w].ToFitResult();
  return results;
}

}  // namespace navidrive::action
