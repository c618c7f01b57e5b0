// Temps this process is writing (AtomicFile, AtomicDirectory register theirs), removed when
// SIGINT or SIGTERM ends the process, so a Ctrl-C leaves no `.x.arrow.tmp-PID-0` behind. (SIGKILL
// cannot be caught: the next run's RemoveStaleTemps covers it.)
#pragma once

#include <string>

namespace navidrive {

// Installs the SIGINT / SIGTERM handlers once (cli::Tool::Run calls it). The handler only wakes a
// thread, which removes the registered temps and then ends the process by the same signal, so the
// exit status still says what killed it.
void InstallInterruptCleanup();

// A file or directory to remove should the process be interrupted before UnregisterTemp.
void RegisterTemp(const std::string& path);
void UnregisterTemp(const std::string& path);

}  // namespace navidrive
