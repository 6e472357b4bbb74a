#pragma once
// `wingswarm paper --slurm`: the paper's study as a Slurm job array. One array task per shard
// (`paper --shard k/n --fly-only`, all writing their flights into one study folder, as a local
// study does: a flight counts only once its trials.yaml is there) and one merge job that
// depends on them (`--dependency=afterok`, `paper --finish`: paper.md once every planned flight is
// there, else the missing ones named). Resubmitting flies only what is missing.
// `wingswarm paper --status OUT` reads what the tasks have written, without asking the scheduler.

#include <string>
#include <vector>

#include "paper_study.hpp"

namespace wingswarm::analysis {

struct SlurmOptions {
  int tasks = 0;                  ///< array tasks (shards); 0: one per flight, at most 100
  std::string partition;          ///< sbatch --partition (empty: the cluster's default)
  std::string time;               ///< --time of each task, e.g. 02:00:00 (empty: the default)
  std::string account;            ///< --account (empty: none)
  int cpus_per_task = 1;          ///< --cpus-per-task: the task's parallel flights (--jobs)
  std::vector<std::string> sbatch_args;  ///< more sbatch options, one #SBATCH line each
  bool dry_run = false;           ///< print the scripts, submit nothing
  std::string sbatch = "sbatch";  ///< the submitting program
};

/// The array task's and the merge job's batch scripts for a study.
struct SlurmScripts {
  std::string array, merge;
  int tasks = 0;
};
SlurmScripts slurm_scripts(const PaperStudyOptions& study, const SlurmOptions& slurm,
                           const std::string& executable);

/// Writes the scripts into OUT/slurm/ and submits them (or prints them, dry run); returns the
/// exit code. @throws std::runtime_error if sbatch fails or says no job id.
int submit_slurm_study(const PaperStudyOptions& study, const SlurmOptions& slurm);

/// Progress of a study folder: flights done and unfinished, trials so far, time left.
std::string study_status(const std::string& out_dir);

}  // namespace wingswarm::analysis
