// The lib boundary for code that may throw (libtorch's c10::Error, std::bad_alloc): no exception
// crosses it; each becomes a Status that names the stage it stopped.
#pragma once

#include <exception>
#include <string_view>

#include "util/status.h"

namespace navidrive {

// Runs `fn` (returning Status or Result<T>) and returns what it returns; an exception it throws
// becomes an internal error "<stage>: <what()>".
template <typename F>
auto CatchExceptions(std::string_view stage, F&& fn) -> decltype(fn()) {
  try {
    return fn();
  } catch (const std::exception& e) {
    return Status::Internal("{}: {}", stage, e.what());
  } catch (...) {
    return Status::Internal("{}: an exception that is not a std::exception", stage);
  }
}

}  // namespace navidrive
