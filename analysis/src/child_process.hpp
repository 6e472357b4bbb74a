#pragma once
// Child processes of the wingswarm tool: the report renderer and the paper study's flights (one
// process per flight: Ipopt's MUMPS must not be shared across threads).

#include <sys/types.h>

#include <string>
#include <vector>

namespace wingswarm::analysis {

/// Starts argv[0] (searched on PATH if it has no '/') with stdout and stderr appended to
/// `log_path` (inherited when empty). @throws std::runtime_error if it cannot be started.
pid_t spawn_process(const std::vector<std::string>& argv, const std::string& log_path);

/// Waits for any child; returns its pid and sets *exit_code (128 + signal when killed); -1 when
/// there is no child left.
pid_t wait_any_child(int* exit_code);

/// Waits for one child; returns its exit code as wait_any_child.
int wait_child(pid_t pid);

/// Runs argv to its end; returns what it printed (stdout and stderr).
/// @throws std::runtime_error with the command and its output if it cannot start or fails.
std::string run_capture(const std::vector<std::string>& argv);

/// This program's own executable (/proc/self/exe).
std::string own_executable();

}  // namespace wingswarm::analysis
