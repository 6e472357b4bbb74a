// `wingswarm paper --slurm` on a real one-node Slurm cluster that the test starts itself from
// Debian's packages (munge, slurmctld, slurmd; configuration and state in a temporary folder,
// every daemon stopped by its pid at the end): the study as a 4-task job array and a merge job
// equals the same study flown locally; a task cancelled mid-flight leaves no flight that counts,
// the merge never runs, and the resubmitted study completes equal to the uninterrupted one.

#include "slurm_study.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "child_process.hpp"

namespace wingswarm::analysis {
namespace {
namespace fs = std::filesystem;
using std::chrono::steady_clock;

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Runs a command line through the shell; its output.
std::string shell(const std::string& cmd, int* rc = nullptr) {
  std::string out;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (p == nullptr) return out;
  char buf[512];
  while (fgets(buf, sizeof buf, p) != nullptr) out += buf;
  const int status = pclose(p);
  if (rc != nullptr) *rc = WIFEXITED(status) ? WEXITSTATUS(status) : 128;
  return out;
}

std::string bound_tables(const std::string& md) { return md.substr(0, md.find("### Time")); }

// One node: munged, slurmctld and slurmd of our own, on ports of our own.
class SlurmCluster {
 public:
  explicit SlurmCluster(const fs::path& dir) : dir_(dir) {
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "state");
    fs::create_directories(dir_ / "spool");
    chmod(dir_.c_str(), 0755);
    const std::string key = (dir_ / "munge.key").string();
    int rc = 0;
    const std::string made = shell("mungekey -c -k " + key + " -b 1024", &rc);
    if (rc != 0) throw std::runtime_error("mungekey: " + made);
    chmod(key.c_str(), 0600);
    pids_.push_back(spawn_process(
        {"munged", "-F", "--force", "-S", (dir_ / "munge.sock").string(), "--key-file=" + key,
         "--log-file=" + (dir_ / "munged.log").string(),
         "--pid-file=" + (dir_ / "munged.pid").string(),
         "--seed-file=" + (dir_ / "munge.seed").string()},
        (dir_ / "munged.out").string()));
    const std::string host = shell("hostname -s").substr(0, shell("hostname -s").find('\n'));
    const int port = 21000 + static_cast<int>(getpid() % 4000) * 2;
    std::ofstream conf(dir_ / "slurm.conf");
    conf << "ClusterName=wingswarm_test\nSlurmctldHost=" << host << "(127.0.0.1)\n"
         << "SlurmctldPort=" << port << "\nSlurmdPort=" << port + 1 << "\nSlurmUser=root\n"
         << "AuthType=auth/munge\nCredType=cred/munge\nAuthInfo=socket=" << (dir_ / "munge.sock").string()
         << "\nStateSaveLocation=" << (dir_ / "state").string()
         << "\nSlurmdSpoolDir=" << (dir_ / "spool").string()
         << "\nSlurmctldPidFile=" << (dir_ / "slurmctld.pid").string()
         << "\nSlurmdPidFile=" << (dir_ / "slurmd.pid").string()
         << "\nSlurmctldLogFile=" << (dir_ / "slurmctld.log").string()
         << "\nSlurmdLogFile=" << (dir_ / "slurmd.log").string()
         << "\nProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n"
         << "JobAcctGatherType=jobacct_gather/none\nAccountingStorageType=accounting_storage/none\n"
         << "JobCompType=jobcomp/filetxt\nJobCompLoc=" << (dir_ / "jobcomp.txt").string()
         << "\nSelectType=select/cons_tres\nSelectTypeParameters=CR_Core\nReturnToService=2\n"
         << "SchedulerParameters=sched_min_interval=0,batch_sched_delay=0,kill_invalid_depend\n"
         << "NodeName=" << host << " NodeAddr=127.0.0.1 CPUs=" << std::thread::hardware_concurrency()
         << " State=UNKNOWN\nPartitionName=debug Default=YES Nodes=ALL MaxTime=INFINITE State=UP\n";
    conf.close();
    setenv("SLURM_CONF", (dir_ / "slurm.conf").c_str(), 1);
    const std::string conf_path = (dir_ / "slurm.conf").string();
    pids_.push_back(spawn_process({"slurmctld", "-D", "-f", conf_path}, (dir_ / "ctld.out").string()));
    pids_.push_back(spawn_process({"slurmd", "-D", "-f", conf_path}, (dir_ / "d.out").string()));
    const auto give_up = steady_clock::now() + std::chrono::seconds(60);
    while (shell("sinfo -h -o %T").find("idle") == std::string::npos) {
      if (steady_clock::now() > give_up) {
        throw std::runtime_error("the test's Slurm node never became idle: " + shell("sinfo") +
                                 slurp(dir_ / "slurmctld.log").substr(0, 3000));
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  }
  ~SlurmCluster() {
    shell("scancel --full --quiet --user=root");
    for (auto it = pids_.rbegin(); it != pids_.rend(); ++it) {
      kill(*it, SIGTERM);
      wait_child(*it);
    }
    unsetenv("SLURM_CONF");
  }

  /// Waits until the scheduler knows none of these jobs (finished, failed or cancelled).
  static bool wait_gone(const std::vector<std::string>& jobs, double seconds) {
    const auto give_up = steady_clock::now() + std::chrono::duration<double>(seconds);
    while (steady_clock::now() < give_up) {
      std::string list;
      for (const auto& j : jobs) list += (list.empty() ? "" : ",") + j;
      if (shell("squeue -h -j " + list + " -o %i").find_first_not_of(" \n") == std::string::npos) {
        return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    return false;
  }

 private:
  fs::path dir_;
  std::vector<pid_t> pids_;
};

// The job ids a submission wrote.
std::pair<std::string, std::string> jobs_of(const fs::path& study) {
  const std::string y = slurp(study / "slurm" / "jobs.yaml");
  const auto value = [&](const std::string& key) {
    const auto at = y.find(key + ": ");
    return y.substr(at + key.size() + 2, y.find('\n', at) - at - key.size() - 2);
  };
  return {value("array"), value("merge")};
}

const std::string kStudy = " --flights 2 --flight-duration 8 --no-progress ";

class SlurmStudy : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("wingswarm_slurm_test_" + std::to_string(getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
    // The same study flown here, two flights at a time: what the cluster must reproduce.
    int rc = 0;
    const std::string out = shell(std::string(WINGSWARM_TOOL) + " paper" + kStudy + "--jobs 2 --out " +
                                  (root_ / "local").string(), &rc);
    ASSERT_EQ(rc, 0) << out;
    local_ = bound_tables(slurp(root_ / "local" / "paper.md"));
    ASSERT_NE(local_.find("box3"), std::string::npos) << local_;
    cluster_ = std::make_unique<SlurmCluster>(root_ / "cluster");
  }
  void TearDown() override {
    cluster_.reset();
    fs::remove_all(root_);
  }
  std::string submit(const fs::path& study) {
    int rc = 0;
    const std::string out = shell(std::string(WINGSWARM_TOOL) + " paper" + kStudy +
                                  "--slurm --tasks 4 --out " + study.string(), &rc);
    EXPECT_EQ(rc, 0) << out;
    return out;
  }
  fs::path root_;
  std::string local_;
  std::unique_ptr<SlurmCluster> cluster_;
};

TEST_F(SlurmStudy, AJobArrayAndItsMergeEqualTheStudyFlownLocally) {
  const fs::path study = root_ / "cluster_study";
  submit(study);
  const auto [array, merge] = jobs_of(study);
  ASSERT_TRUE(SlurmCluster::wait_gone({array, merge}, 300)) << shell("squeue");
  ASSERT_TRUE(fs::is_regular_file(study / "paper.md")) << slurp(study / "slurm" / "merge.log")
                                                        << slurp(study / "slurm" / "task-1.log");
  EXPECT_EQ(bound_tables(slurp(study / "paper.md")), local_);
  for (int task = 1; task <= 4; ++task) {
    EXPECT_TRUE(fs::is_regular_file(study / "slurm" / ("task-" + std::to_string(task) + ".log")));
  }
  const std::string status = study_status(study.string());
  EXPECT_NE(status.find("4 of 4 flights done"), std::string::npos) << status;
  EXPECT_NE(status.find("paper.md written"), std::string::npos) << status;
}

TEST_F(SlurmStudy, ATaskCancelledMidFlightIsFlownAgainWhenTheStudyIsResubmitted) {
  const fs::path study = root_ / "cluster_study";
  submit(study);
  const auto [array, merge] = jobs_of(study);
  // Task 2 running its flight: cancel it (as a preemption would).
  const std::string task = array + "_2";
  const auto give_up = steady_clock::now() + std::chrono::seconds(120);
  bool running = false;
  while (!running && steady_clock::now() < give_up) {
    running = shell("squeue -h -j " + task + " -o %T").find("RUNNING") != std::string::npos &&
              fs::exists(study / "flights");
    if (!running) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_TRUE(running) << shell("squeue");
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // into its flight
  shell("scancel " + task);
  ASSERT_TRUE(SlurmCluster::wait_gone({array, merge}, 300)) << shell("squeue");
  // The merge did not run (a task failed); what the cancelled task left does not count.
  EXPECT_FALSE(fs::exists(study / "paper.md"));
  const std::string status = study_status(study.string());
  EXPECT_EQ(status.find("4 of 4 flights done"), std::string::npos) << status;
  int rc = 0;
  const std::string finish = shell(std::string(WINGSWARM_TOOL) + " paper" + kStudy + "--finish --out " +
                                   study.string(), &rc);
  EXPECT_NE(rc, 0);
  EXPECT_NE(finish.find("lacks 1 of its flights"), std::string::npos) << finish;
  // Resubmitted: only the missing flight flies, and the study is the uninterrupted one.
  submit(study);
  const auto [array2, merge2] = jobs_of(study);
  ASSERT_TRUE(SlurmCluster::wait_gone({array2, merge2}, 300)) << shell("squeue");
  ASSERT_TRUE(fs::is_regular_file(study / "paper.md")) << slurp(study / "slurm" / "merge.log");
  EXPECT_EQ(bound_tables(slurp(study / "paper.md")), local_);
}

}  // namespace
}  // namespace wingswarm::analysis
