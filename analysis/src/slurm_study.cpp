#include "slurm_study.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "child_process.hpp"
#include "wingswarm/core/yaml_config.hpp"

namespace wingswarm::analysis {
namespace {

namespace fs = std::filesystem;

// A word for a shell script, single-quoted.
std::string quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') {
      out.append("'\\''");
    } else {
      out.push_back(c);
    }
  }
  out.push_back('\'');
  return out;
}

std::string joined(const std::vector<std::string>& words) {
  std::string out;
  for (const std::string& w : words) {
    if (!out.empty()) out.push_back(' ');
    out.append(quoted(w));
  }
  return out;
}

// The job id sbatch --parsable printed ("123" or "123;cluster").
std::string job_id_of(const std::string& out) {
  std::string id;
  for (char c : out) {
    if (c >= '0' && c <= '9') {
      id += c;
    } else if (!id.empty()) {
      break;
    }
  }
  if (id.empty()) throw std::runtime_error("sbatch printed no job id: " + out);
  return id;
}

std::string header(const std::string& name, const std::string& log, const SlurmOptions& s) {
  std::ostringstream o;
  o << "#!/bin/bash\n#SBATCH --job-name=" << name << "\n#SBATCH --output=" << log << "\n";
  if (!s.partition.empty()) o << "#SBATCH --partition=" << s.partition << "\n";
  if (!s.time.empty()) o << "#SBATCH --time=" << s.time << "\n";
  if (!s.account.empty()) o << "#SBATCH --account=" << s.account << "\n";
  for (const std::string& a : s.sbatch_args) o << "#SBATCH " << a << "\n";
  return o.str();
}

}  // namespace

SlurmScripts slurm_scripts(const PaperStudyOptions& study, const SlurmOptions& slurm,
                           const std::string& executable) {
  if (slurm.cpus_per_task < 1) throw std::invalid_argument("--cpus-per-task must be >= 1");
  if (slurm.tasks < 0) throw std::invalid_argument("--tasks must be >= 0");
  const fs::path out = fs::absolute(study.out_dir);
  PaperStudyOptions all = study;
  all.out_dir = out.string();
  const std::size_t planned = [&] {
    PaperStudyOptions p = all;
    p.shard_index = 1;
    p.shard_count = 1;
    return plan_study(p).size();
  }();
  if (planned == 0) throw std::invalid_argument("the study plans no flight");
  SlurmScripts s;
  s.tasks = slurm.tasks > 0 ? slurm.tasks : static_cast<int>(std::min<std::size_t>(planned, 100));
  s.tasks = std::min(s.tasks, static_cast<int>(planned));
  std::vector<std::string> args = {executable, "paper", "--out", out.string()};
  for (const std::string& a : study_arguments(all)) args.push_back(a);
  const fs::path dir = out / "slurm";
  std::ostringstream a;
  a << header("wingswarm-paper", (dir / "task-%a.log").string(), slurm)
    << "#SBATCH --array=1-" << s.tasks << "\n#SBATCH --cpus-per-task=" << slurm.cpus_per_task
    << "\n# One shard of the study: its missing flights, into the study folder.\nset -eu\n"
    << "exec " << joined(args) << " --shard \"${SLURM_ARRAY_TASK_ID}/" << s.tasks
    << "\" --jobs \"${SLURM_CPUS_PER_TASK:-" << slurm.cpus_per_task
    << "}\" --fly-only --no-progress\n";
  s.array = a.str();
  std::ostringstream m;
  m << header("wingswarm-paper-merge", (dir / "merge.log").string(), slurm)
    << "#SBATCH --cpus-per-task=1\n# paper.md once every planned flight is there.\nset -eu\n"
    << "exec " << joined(args) << " --finish" << (study.report ? " --report" : "")
    << " --no-progress\n";
  s.merge = m.str();
  return s;
}

int submit_slurm_study(const PaperStudyOptions& study, const SlurmOptions& slurm) {
  const SlurmScripts s = slurm_scripts(study, slurm, own_executable());
  if (slurm.dry_run) {
    std::printf("# array: %d task(s)\n%s\n# merge (after every task succeeded)\n%s", s.tasks,
                s.array.c_str(), s.merge.c_str());
    return 0;
  }
  const fs::path out = fs::absolute(study.out_dir);
  const fs::path dir = out / "slurm";
  fs::create_directories(dir);
  {
    PaperStudyOptions p = study;
    p.out_dir = out.string();
    p.shard_index = 1;
    p.shard_count = 1;
    std::ofstream planned(out / "planned.txt");
    for (const FlightJob& j : plan_study(p)) planned << fs::path(j.dir).filename().string() << "\n";
  }
  std::ofstream(dir / "study.sbatch") << s.array;
  std::ofstream(dir / "merge.sbatch") << s.merge;
  const std::string array_id =
      job_id_of(run_capture({slurm.sbatch, "--parsable", (dir / "study.sbatch").string()}));
  // The merge job goes if a task fails (its dependency can never be met), rather than waiting.
  const std::string merge_id = job_id_of(
      run_capture({slurm.sbatch, "--parsable", "--dependency=afterok:" + array_id,
                   "--kill-on-invalid-dep=yes", (dir / "merge.sbatch").string()}));
  std::ofstream(dir / "jobs.yaml") << "array: " << array_id << "\nmerge: " << merge_id
                                   << "\ntasks: " << s.tasks << "\n";
  std::printf("wingswarm paper: submitted job array %s (%d tasks) and merge job %s; progress: "
              "wingswarm paper --status %s\n",
              array_id.c_str(), s.tasks, merge_id.c_str(), out.string().c_str());
  return 0;
}

std::string study_status(const std::string& out_dir) {
  const fs::path out(out_dir);
  if (!fs::is_directory(out)) throw std::runtime_error("no study folder " + out_dir);
  std::vector<std::string> planned;
  {
    std::ifstream f(out / "planned.txt");
    for (std::string line; std::getline(f, line);) {
      if (!line.empty()) planned.push_back(line);
    }
  }
  std::size_t done = 0, unfinished = 0;
  std::uint64_t trials = 0, violations = 0;
  double wall = 0.0;
  std::vector<std::string> seen;
  if (fs::is_directory(out / "flights")) {
    for (const auto& e : fs::directory_iterator(out / "flights")) {
      if (!e.is_directory()) continue;
      seen.push_back(e.path().filename().string());
      const fs::path t = e.path() / "trials.yaml";
      if (!fs::is_regular_file(t)) {
        ++unfinished;
        continue;
      }
      try {
        const core::ConfigNode n = core::ConfigNode::load_file(t.string());
        trials += static_cast<std::uint64_t>(n.number_or("trials", 0.0));
        violations += static_cast<std::uint64_t>(n.number_or("violations", 0.0));
        wall += n.number_or("wall_time", 0.0);
        ++done;
      } catch (const std::exception&) {
        ++unfinished;  // a trials.yaml being replaced
      }
    }
  }
  const std::size_t total = planned.empty() ? seen.size() : planned.size();
  const std::size_t left = total > done ? total - done : 0;
  std::ostringstream o;
  o << "study " << out_dir << ": " << done << " of " << total << " flights done, " << unfinished
    << " started and not finished (running, failed or preempted), " << left << " left\n"
    << "  trials so far: " << trials << ", outside the tube: " << violations << "\n";
  if (done > 0) {
    const double per_flight = wall / static_cast<double>(done);
    char line[160];
    std::snprintf(line, sizeof line,
                  "  %.1f s of wall time per flight; about %.0f s of flight time left (divide by "
                  "the tasks running at once)\n",
                  per_flight, per_flight * static_cast<double>(left));
    o << line;
  }
  o << (fs::is_regular_file(out / "paper.md") ? "  paper.md written\n" : "  no paper.md yet\n");
  return o.str();
}

}  // namespace wingswarm::analysis
