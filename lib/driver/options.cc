// Validation of the train / predict options (what the flags can get wrong, named by flag).
#include "driver/options.h"

#include <algorithm>
#include <cmath>
#include <thread>

#include "util/logging.h"

namespace navidrive::driver {

const char* DeviceName(Device device) { return device == Device::kCuda ? "cuda" : "cpu"; }

Result<Device> ParseDevice(std::string_view name) {
  if (name == "cpu") return Device::kCpu;
  if (name == "cuda") return Device::kCuda;
  return Status::InvalidArgument("--device must be cpu or cuda, not '{}'", name);
}

const char* DecoderName(Decoder decoder) { return decoder == Decoder::kReference ? "reference" : "shared-prefix"; }

Result<Decoder> ParseDecoder(std::string_view name) {
  if (name == "shared-prefix") return Decoder::kSharedPrefix;
  if (name == "reference") return Decoder::kReference;
  return Status::InvalidArgument("--decoder must be shared-prefix or reference, not '{}'", name);
}

const char* TrainStepName(TrainStep step) { return step == TrainStep::kReference ? "reference" : "fast"; }

Result<TrainStep> ParseTrainStep(std::string_view name) {
  if (name == "fast") return TrainStep::kFast;
  if (name == "reference") return TrainStep::kReference;
  return Status::InvalidArgument("--step must be fast or reference, not '{}'", name);
}

const char* TrainPrecisionName(TrainPrecision p) {
  return p == TrainPrecision::kBf16 ? "bf16" : p == TrainPrecision::kFloat ? "fp32" : "auto";
}

Result<TrainPrecision> ParseTrainPrecision(std::string_view name) {
  if (name == "auto") return TrainPrecision::kAuto;
  if (name == "fp32") return TrainPrecision::kFloat;
  if (name == "bf16") return TrainPrecision::kBf16;
  return Status::InvalidArgument("--precision must be auto, fp32 or bf16, not '{}'", name);
}

Result<Selection> ParseSelection(std::string_view name) {
  if (name == "clusters") return Selection::kClusters;
  if (name == "risk") return Selection::kRisk;
  return Status::InvalidArgument("--select '{}': expected risk or clusters", name);
}

namespace {

// Training's torch threads: 0 (torch's default) or more; TrainThreads caps them at the cores.
Status CheckThreads(int threads) {
  if (threads < 0) return Status::InvalidArgument("--threads must be >= 0 (0: the default), not {}", threads);
  return Status::Ok();
}

Status CheckSchedule(const TrainOptions& o) {
  if (o.epochs < 1) return Status::InvalidArgument("--epochs must be >= 1");
  if (o.max_steps == 0 || o.max_steps < -1) {
    return Status::InvalidArgument("--max-steps must be -1 (all of them) or >= 1, not {}", o.max_steps);
  }
  if (o.grad_accum < 1 || o.batch_size < 1) return Status::InvalidArgument("--grad-accum and --batch-size must be >= 1");
  if (!(o.lr > 0) || !(o.weight_decay >= 0) || !(o.clip_norm > 0)) {
    return Status::InvalidArgument("--lr, --clip must be > 0, --weight-decay >= 0");
  }
  if (o.warmup_frac < 0 || o.warmup_frac >= 1 || o.min_lr_frac < 0 || o.min_lr_frac > 1) {
    return Status::InvalidArgument("--warmup-frac must be in [0, 1) and --min-lr-frac in [0, 1]");
  }
  return Status::Ok();
}

// The shards the prompt and the model kind need.
Status CheckInputs(const TrainOptions& o) {
  const bool lm = o.model.kind == ModelKind::kLm;
  if (o.prompt.reason && o.train.reasons.empty() && lm) {
    return Status::InvalidArgument("--reasons is required with --reason (or pass --no-reason)");
  }
  if (o.prompt.reason_from != ReasonFrom::kOwn && (!o.prompt.reason || !lm)) {
    return Status::InvalidArgument("--reason-from {} moves the reasoning of an LM prompt: it needs --reason and --model lm",
                                   ReasonFromName(o.prompt.reason_from));
  }
  if (o.prompt.command && o.train.commands.empty()) {
    return Status::InvalidArgument("--commands is required with --command (or pass --no-command)");
  }
  if (!lm && o.train.commands.empty()) return Status::InvalidArgument("--model mlp needs --commands (its one-hot input)");
  if (!lm && o.prompt.target == Target::kActions) {
    return Status::InvalidArgument("--target actions is the LM's: --model mlp predicts waypoints from the ego state "
                                   "and the command (drop --target actions, or train --model lm)");
  }
  if (o.prompt.target == Target::kActions && o.train.actions.empty()) {
    return Status::InvalidArgument("--actions is required with --target actions");
  }
  if (!o.init_dir.empty() && !lm) return Status::InvalidArgument("--init needs --model lm");
  return Status::Ok();
}

// 0, negative, NaN and infinite bounds are refused: a bound is a finite number of meters.
Status CheckMaxStep(double max_step_m) {
  if (max_step_m > 0 && std::isfinite(max_step_m)) return Status::Ok();
  return Status::InvalidArgument("--max-step-m must be a finite number of meters > 0, not {}", max_step_m);
}

}  // namespace

int TrainThreads(int threads) {
  const int cores = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  if (threads <= cores) return threads;
  log::Warn("--threads {}: this machine has {} cores, and more threads only contend: training uses {}", threads,
            cores, cores);
  return cores;
}

Status TrainOptions::Check() const {
  if (train.clips.empty()) return Status::InvalidArgument("--clips is required");
  if (out_dir.empty()) return Status::InvalidArgument("--out is required");
  if (resume && overwrite) {
    return Status::InvalidArgument("--resume continues the run in --out, --overwrite replaces it: give one of them");
  }
  NAVI_RETURN_IF_ERROR(CheckThreads(threads));
  NAVI_RETURN_IF_ERROR(CheckMaxStep(model.max_step_m));
  if (precision == TrainPrecision::kBf16 && step == TrainStep::kReference) {
    return Status::InvalidArgument("--precision bf16 sets the fast step's products; --step reference is torch's float "
                                   "autograd (drop one of them)");
  }
  if (!(reason_dropout >= 0 && reason_dropout <= 1)) {
    return Status::InvalidArgument("--reason-dropout must be a probability in [0, 1], not {}", reason_dropout);
  }
  if (reason_dropout > 0 && !prompt.reason) {
    return Status::InvalidArgument("--reason-dropout {} leaves out reasoning that --no-reason already leaves out: "
                                   "give --reason", reason_dropout);
  }
  NAVI_RETURN_IF_ERROR(CheckSchedule(*this));
  NAVI_RETURN_IF_ERROR(CheckInputs(*this));
  NAVI_RETURN_IF_ERROR(dist.Check());
  return model.Check();
}

Status PredictOptions::Check() const {
  if (model_dir.empty()) return Status::InvalidArgument("--model is required");
  if (shards.clips.empty()) return Status::InvalidArgument("--clips is required");
  if (out_path.empty()) return Status::InvalidArgument("--out is required");
  if (k < 1 || k > 64) return Status::InvalidArgument("--k must be in [1, 64]");
  if (samples != 0 && (samples < k || samples > 256)) return Status::InvalidArgument("--samples must be 0 or in [--k, 256]");
  if (!ensemble.empty() && samples < static_cast<int>(ensemble.size()) + 1) {
    return Status::InvalidArgument("--model given {} times: an ensemble pools its models' samples, so --samples must "
                                   "be at least {} (it is {})", ensemble.size() + 1, ensemble.size() + 1, samples);
  }
  if (!(temperature > 0) || !(top_p > 0) || top_p > 1) {
    return Status::InvalidArgument("--temperature must be > 0 and --top-p in (0, 1]");
  }
  if (batch_size < 0 || stride < 1) {
    return Status::InvalidArgument("--batch-size must be >= 0 (0: about {} rows per batch) and --stride >= 1",
                                   kAutoBatchRows);
  }
  if (threads < 0) return Status::InvalidArgument("--threads must be >= 0 (0: one per core)");
  if (max_step_m.has_value()) {
    NAVI_RETURN_IF_ERROR(CheckMaxStep(*max_step_m));
    if (!constrained) {
      return Status::InvalidArgument("--max-step-m bounds the grammar-constrained decode; --unconstrained has none");
    }
  }
  return Status::Ok();
}

int PredictOptions::ClipsPerBatch() const {
  if (batch_size > 0) return batch_size;
  const int rows = device == Device::kCpu ? kAutoBatchRows : kAutoBatchRowsGpu;
  return std::max(1, rows / (samples > 0 ? samples : k));
}

namespace {

struct Names {
  const char* rank;
  const char* world;
};

Names VariableNames(const std::string& launcher) {
  if (launcher == "srun") return {"SLURM_PROCID", "SLURM_NTASKS"};
  return {"RANK", "WORLD_SIZE"};
}

}  // namespace

Status DistributedOptions::Check() const {
  const Names names = VariableNames(launcher);
  if (world_size < 1) return Status::InvalidArgument("{}={} must be >= 1", names.world, world_size);
  if (rank < 0 || rank >= world_size) {
    return Status::InvalidArgument("{}={} must be in [0, {}={})", names.rank, rank, names.world, world_size);
  }
  if (timeout_s < 1) return Status::InvalidArgument("--dist-timeout must be >= 1 s");
  if (!enabled()) return Status::Ok();
  if (master_addr.empty()) {
    return Status::InvalidArgument(
        "{}={} but MASTER_ADDR is not set: give the host of rank 0 (torchrun and srun set it; by hand, "
        "MASTER_ADDR=host MASTER_PORT=port)",
        names.world, world_size);
  }
  if (master_port < 1 || master_port > 65535) {
    return Status::InvalidArgument("MASTER_PORT={} must be in [1, 65535]", master_port);
  }
  return Status::Ok();
}

}  // namespace navidrive::driver
