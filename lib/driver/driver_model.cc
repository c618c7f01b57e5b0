#include "driver/driver_model.h"

namespace navidrive::driver {

std::unique_ptr<DriverModel> MakeDriverModel(ModelKind kind) {
  switch (kind) {
    case ModelKind::kMlp:
      return NewMlpModel();
    case ModelKind::kLm:
      break;
  }
  return NewLmModel();
}

}  // namespace navidrive::driver
