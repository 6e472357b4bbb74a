// wingswarm: analysis of flights.
//   wingswarm report RUN_DIR... [--out DIR]   the paper's figures and tables for run folders
//   wingswarm paper [--flights N ...]         the paper's simulation study (bound and its check)
//   wingswarm paper --merge DIR...            merges split studies
//   wingswarm fly --scenario box --planes 3 --duration 60 [--clock real|lockstep]
//                                             a distributed flight: world and agents as processes
//   wingswarm fly ... --hosts netns [--no-multicast] [--loss-plan P] [--cut AGENT,START,SECONDS]
//                                             the same, each process its own host, faults injected
//   wingswarm netsweep --out DIR [--losses 0,0.1,0.3,0.5] [--traffic plan,state] [--seeds 1-3]
//                                             the network lab over a grid of injected loss
//   wingswarm fly ... --view [PORT]           the same, with the live view on localhost:PORT (8080)
//   wingswarm fly ... --io lab [--lab DIR] [--steps]   the world as the lab: every real process
//                                             (mocap gateway, agents, rc_gateways; docs/lab-sim.md)
//   wingswarm steps --id N --config FILE [--domain D] [--profile P] [--amplitude A] [--out CSV]
//                                             a single-surface test of plane N as its commands
//   wingswarm view [RUN_DIR] [...]            wingswarm-view: the live swarm or a run's replay
//   wingswarm merge RUN                       merges a flight flown by hand (agents in RUN/agents/N)
//   wingswarm config [--scenario ...] [--set KEY=VALUE] [--out FILE]   a scenario file
//   wingswarm topic list | echo TOPIC [--id N] [--csv] | hz [TOPIC...] | record --out DIR
//                    [--domain D] [--profile P] [--duration S]
//                                             what is on the swarm's DDS bus
//   wingswarm netloss --config FILE --agent N --world-address IP --agent-addresses IP,...
//                                             one host's nftables rules for network.loss_*

#include <CLI/CLI.hpp>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <exception>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "netlab.hpp"
#include "network_sweep.hpp"
#include "paper_study.hpp"
#include "slurm_study.hpp"
#include "child_process.hpp"
#include "surface_steps.hpp"
#include "swarm_launcher.hpp"
#include "topic_tool.hpp"
#include "report_writer.hpp"

namespace {

namespace analysis = wingswarm::analysis;

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

// "A-B" or "A" into a seed range.
bool parse_range(const std::string& text, std::uint64_t* from, std::uint64_t* to) {
  const std::size_t dash = text.find('-');
  try {
    std::size_t used = 0;
    *from = std::stoull(text.substr(0, dash), &used);
    if (used != (dash == std::string::npos ? text.size() : dash)) return false;
    *to = *from;
    if (dash != std::string::npos) {
      const std::string rest = text.substr(dash + 1);
      *to = std::stoull(rest, &used);
      if (used != rest.size()) return false;
    }
  } catch (const std::exception&) {
    return false;
  }
  return *from >= 1 && *to >= *from;
}

bool parse_shard(const std::string& text, int* k, int* n) {
  const std::size_t slash = text.find('/');
  if (slash == std::string::npos) return false;
  try {
    *k = std::stoi(text.substr(0, slash));
    *n = std::stoi(text.substr(slash + 1));
  } catch (const std::exception&) {
    return false;
  }
  return *n >= 1 && *k >= 1 && *k <= *n;
}

// The scenario's options shared by fly and config: named ones are --set of their keys, in front
// of the explicit ones.
struct ScenarioFlags {
  std::string config_file, scenario, planes, duration, seed, loss_plan, loss_state, loss_command,
      cut;
  std::vector<std::string> sets;

  void add_to(CLI::App* app) {
    app->add_option("--config", config_file, "scenario file to start from (YAML)")
        ->check(CLI::ExistingFile);
    app->add_option("--scenario", scenario, "box or search")->check(CLI::IsMember({"box", "search"}));
    app->add_option("--planes", planes, "number of planes");
    app->add_option("--duration", duration, "flight time [s]");
    app->add_option("--seed", seed, "seed of every random draw");
    app->add_option("--loss-plan", loss_plan, "network.loss_plan: peers' plans dropped [0, 1]");
    app->add_option("--loss-state", loss_state, "network.loss_state: state to agents dropped [0, 1]");
    app->add_option("--loss-command", loss_command,
                    "network.loss_command: commands to the world dropped [0, 1]");
    app->add_option("--cut", cut, "AGENT,START,SECONDS: that agent's link down for SECONDS from "
                    "START after the flight starts (network.cut_*)");
    app->add_option("--set", sets, "KEY=VALUE: any setting of the scenario file")
        ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  }
  /// @throws std::invalid_argument for a malformed --cut.
  std::vector<std::string> all_sets() const {
    std::vector<std::string> out;
    const auto named = [&](const char* key, const std::string& v) {
      if (!v.empty()) out.push_back(std::string(key) + "=" + v);
    };
    named("scenario.name", scenario);
    named("scenario.planes", planes);
    named("scenario.duration", duration);
    named("seed", seed);
    named("network.loss_plan", loss_plan);
    named("network.loss_state", loss_state);
    named("network.loss_command", loss_command);
    if (!cut.empty()) {
      int agent = 0;
      double start = 0.0, seconds = 0.0;
      char tail = 0;
      if (std::sscanf(cut.c_str(), "%d,%lf,%lf%c", &agent, &start, &seconds, &tail) != 3) {
        throw std::invalid_argument("--cut wants AGENT,START,SECONDS, not '" + cut + "'");
      }
      out.push_back("network.cut_agent=" + std::to_string(agent));
      out.push_back("network.cut_start=" + std::to_string(start));
      out.push_back("network.cut_seconds=" + std::to_string(seconds));
    }
    out.insert(out.end(), sets.begin(), sets.end());
    return out;
  }
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"wingswarm: reports and the paper's simulation study from run folders"};
  app.require_subcommand(1);
  app.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);

  // report
  CLI::App* report = app.add_subcommand("report", "write the report (Markdown, HTML, PNG figures)");
  std::vector<std::string> run_dirs;
  analysis::ReportOptions ro;
  bool no_render = false;
  report->add_option("runs", run_dirs, "run folders, or folders holding run folders")
      ->required()
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  report->add_option("--out", ro.out_dir,
                     "report folder (default: RUN/report for one run, "
                     "else ./report)");
  report->add_option("--title", ro.title, "report title");
  report->add_option("--aircraft", ro.read.aircraft_override,
                     "aircraft file (default: the one config.yaml names, else the project's)");
  report->add_option("--rho", ro.analysis.tube.rho, "tube radius rho [m] (default: the run's)")
      ->check(CLI::Range(0.0, 100.0));
  report->add_option("--epsilon", ro.analysis.tube.epsilon, "replanning bound epsilon [m]")
      ->check(CLI::Range(0.0, 100.0));
  report
      ->add_option("--bound-fraction", ro.analysis.bound_fraction,
                   "share of the flights (or planes) that make the bound")
      ->check(CLI::Range(0.01, 0.99));
  report->add_option("--split-seed", ro.analysis.seed, "seed of the bound / check splits");
  report->add_flag("--data-only", no_render, "write the data files, do not render");

  // paper
  CLI::App* paper =
      app.add_subcommand("paper", "the paper's simulation study (1- and 3-plane box)");
  analysis::PaperStudyOptions po;
  std::string seeds, shard;
  bool quick = false, no_progress = false;
  paper->add_option("--out", po.out_dir, "study folder")->capture_default_str();
  paper
      ->add_option("--flights", po.flights,
                   "flights per maneuver (default: enough for the paper's trial counts)")
      ->check(CLI::Range(1, 100000));
  paper->add_option("--flight-duration", po.flight_duration, "virtual seconds per flight")
      ->check(CLI::Range(1.0, 3600.0))
      ->capture_default_str();
  paper->add_option("--seeds", seeds, "seeds FROM-TO of each maneuver (overrides --flights)");
  paper->add_option("--shard", shard, "fly shard k/n of the flights (index % n == k - 1)");
  paper->add_option("--jobs,-j", po.jobs, "parallel flight processes")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  paper->add_option("--maneuvers", po.scenarios, "only these: box1, box3")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)
      ->check(CLI::IsMember({"box1", "box3"}));
  paper->add_option("--aircraft", po.aircraft, "aircraft file")->check(CLI::ExistingFile);
  paper
      ->add_option("--model-error", po.model_error,
                   "truth parameters scaled by 1 + U(-e, e) (default: the simulator's)")
      ->check(CLI::Range(0.0, 0.49));
  paper
      ->add_option("--gust", po.gust_sigma,
                   "wind gust sigma per axis [m/s] (default: the simulator's)")
      ->check(CLI::Range(0.0, 5.0));
  paper->add_option("--merge", po.merge, "merge these study folders (fly nothing)")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  paper->add_option("--split-seed", po.split_seed, "seed of the bound / check split");
  paper->add_flag("--report", po.report, "also write the full report over every flight");
  paper->add_flag("--quick", quick, "a small study: 2 flights of 5 s per maneuver");
  paper->add_flag("--no-progress", no_progress, "no progress bar");
  paper->add_flag("--fly-only", po.fly_only,
                  "fly this invocation's flights into --out, write no paper.md (a cluster task)");
  paper->add_flag("--finish", po.finish,
                  "fly nothing: write paper.md from --out's flights, refusing if any is missing");
  // On a Slurm cluster.
  analysis::SlurmOptions so;
  bool slurm = false;
  std::string status_dir;
  paper->add_flag("--slurm", slurm,
                  "submit the study as a Slurm job array and a dependent merge job");
  paper->add_option("--tasks", so.tasks, "--slurm: array tasks (default: one per flight, at most 100)")
      ->check(CLI::Range(1, 100000));
  paper->add_option("--partition", so.partition, "--slurm: sbatch --partition");
  paper->add_option("--time", so.time, "--slurm: each task's --time, e.g. 02:00:00");
  paper->add_option("--account", so.account, "--slurm: sbatch --account");
  paper->add_option("--cpus-per-task", so.cpus_per_task,
                    "--slurm: CPUs per task, its parallel flights")
      ->check(CLI::Range(1, 1024));
  paper->add_option("--sbatch-arg", so.sbatch_args, "--slurm: one more sbatch option (repeatable)")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  paper->add_flag("--dry-run", so.dry_run, "--slurm: print the batch scripts, submit nothing");
  paper->add_option("--status", status_dir,
                    "progress of a study folder (flights done, trials, time left), then exit");

  // paper-flight: one flight of the study, run as a child process by `paper`.
  CLI::App* flight = app.add_subcommand("paper-flight", "");
  flight->group("");
  analysis::FlightJob job;
  std::string flight_aircraft;
  flight->add_option("--scenario", job.scenario)->required();
  flight->add_option("--planes", job.planes)->required();
  flight->add_option("--duration", job.duration)->required();
  flight->add_option("--seed", job.seed)->required();
  flight->add_option("--out", job.dir)->required();
  flight->add_option("--aircraft", flight_aircraft);
  flight->add_option("--model-error", job.model_error)->required()->check(CLI::Range(0.0, 0.49));
  flight->add_option("--gust", job.gust_sigma)->required()->check(CLI::Range(0.0, 5.0));

  // fly
  CLI::App* fly = app.add_subcommand(
      "fly", "a distributed flight: wingswarm-world and one wingswarm-agent per plane over DDS");
  analysis::FlyOptions fo;
  ScenarioFlags fly_flags;
  bool fly_no_report = false, fly_no_progress = false, fly_no_multicast = false;
  fly_flags.add_to(fly);
  fly->add_option("--hosts", fo.hosts,
                  "local (this host's network) or netns (each process its own host, network "
                  "faults injected; root)")
      ->check(CLI::IsMember({"local", "netns"}))
      ->capture_default_str();
  fly->add_flag("--no-multicast", fly_no_multicast,
                "netns: discovery by initial peers, every multicast datagram dropped");
  fly->add_option("--clock", fo.clock, "real (system clock) or lockstep (the world's clock)")
      ->check(CLI::IsMember({"real", "lockstep"}))
      ->capture_default_str();
  fly->add_option("--out", fo.out_dir, "run folder (default: runs/<stamp>-fly)");
  fly->add_option("--domain", fo.domain, "DDS domain")->check(CLI::Range(0, 232))->capture_default_str();
  fly->add_option("--profile", fo.profile,
                  "DDS participant profile of every process (default: wingswarm.loopback, with "
                  "--hosts netns wingswarm.udp)");
  fly->add_option("--secure", fo.secure_dir,
                  "DDS Security: the folder made by scripts/swarm_pki.sh (default: off)")
      ->check(CLI::ExistingDirectory);
  fly->add_flag("--no-report", fly_no_report, "merge and summarize only, no report");
  fly->add_flag("--no-progress", fly_no_progress, "no progress line");
  fly->add_option("--view", fo.view_port,
                  "the live view in the browser beside the flight, on this port of localhost")
      ->expected(0, 1)
      ->default_str("8080")
      ->check(CLI::Range(1, 65535));

  fly->add_option("--io", fo.io,
                  "dds (the world publishes state, obeys commands) or lab (the world is the lab: "
                  "NatNet and MSP on ptys, with wingswarm-mocap and an rc_gateway per plane)")
      ->check(CLI::IsMember({"dds", "lab"}))
      ->capture_default_str();
  fly->add_option("--lab", fo.lab_dir,
                  "--io lab: the lab folder (lab.yaml, mocap.yaml, rc_gateway_N.yaml; default "
                  "config/lab-sim)")
      ->check(CLI::ExistingDirectory);
  fly->add_flag("--steps", fo.surface_steps,
                "--io lab, 1 plane: `wingswarm steps` commands it instead of its agent (the "
                "single-surface axis and sign check)");
  fly->add_option("--command-latency", fo.command_latency,
                  "every agent's --command-latency: its state predicted this far past each cycle "
                  "[s] (default: none)")
      ->check(CLI::Range(0.0, 0.5));
  fly->add_option("--world-arg", fo.world_args,
                  "one more argument of wingswarm-world (e.g. --natnet-pause=8,0.5); repeatable")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);

  // steps: a single-surface test of one plane, published as its commands.
  CLI::App* steps = app.add_subcommand(
      "steps", "a single-surface test: one plane's commands, trim then aileron, elevator and "
               "rudder steps (in place of its agent)");
  analysis::SurfaceStepOptions so_steps;
  steps->add_option("--id", so_steps.plane, "the plane")->check(CLI::Range(1, 1000));
  steps->add_option("--config", so_steps.config_file, "the swarm's scenario file (aircraft, "
                    "cruise speed)")->required()->check(CLI::ExistingFile);
  steps->add_option("--domain", so_steps.domain, "DDS domain")->check(CLI::Range(0, 232));
  steps->add_option("--profile", so_steps.profile, "DDS participant profile")
      ->capture_default_str();
  steps->add_option("--epoch", so_steps.epoch, "swarm time = system clock - epoch [s]");
  steps->add_option("--out", so_steps.out_csv, "CSV of every command sent");
  steps->add_option("--amplitude", so_steps.steps.amplitude, "each step on top of trim [rad]")
      ->capture_default_str();
  steps->add_option("--hold", so_steps.steps.hold, "each half of a doublet [s]")->capture_default_str();
  steps->add_option("--rest", so_steps.steps.rest, "trim after each doublet [s]")
      ->capture_default_str();
  steps->add_option("--settle", so_steps.steps.settle, "trim before the first step [s]")
      ->capture_default_str();

  // view: wingswarm-view (built beside this program), with every argument passed on.
  CLI::App* view = app.add_subcommand(
      "view", "the swarm in the browser: live over DDS, or RUN_DIR replayed (wingswarm-view)");
  view->prefix_command();
  view->set_help_flag();  // --help goes to wingswarm-view, which knows its options

  // merge: a distributed flight's folder flown by hand (world and agents started one by one).
  CLI::App* merge = app.add_subcommand(
      "merge", "merge a distributed flight's agents' tables (RUN/agents/N) into RUN, summarize");
  std::string merge_dir;
  merge->add_option("run", merge_dir, "the world's run folder, with agents/N/ inside")
      ->required()
      ->check(CLI::ExistingDirectory);

  // config: a scenario file, validated, as every process reads it.
  CLI::App* config = app.add_subcommand("config", "write a scenario file (validated)");
  ScenarioFlags config_flags;
  std::string config_out;
  config_flags.add_to(config);
  config->add_option("--out", config_out, "file to write (default: standard output)");

  // netloss: one host's nftables rules for a scenario's network faults (containers, own labs).
  CLI::App* netloss = app.add_subcommand(
      "netloss", "print the nftables ruleset of one host for the scenario's network.loss_*");
  std::string nl_config, nl_world, nl_agents;
  int nl_agent = 0, nl_domain = 0;
  bool nl_block_multicast = false;
  netloss->add_option("--config", nl_config, "the swarm's scenario file")->required()
      ->check(CLI::ExistingFile);
  netloss->add_option("--agent", nl_agent, "agent id of this host (0: the world's host)")
      ->required()->check(CLI::Range(0, 16));
  netloss->add_option("--world-address", nl_world, "the world's IPv4 address")->required();
  netloss->add_option("--agent-addresses", nl_agents, "agents' IPv4 addresses, id order (A,B,...)")
      ->required();
  netloss->add_option("--domain", nl_domain, "DDS domain")->check(CLI::Range(0, 232));
  netloss->add_flag("--block-multicast", nl_block_multicast, "drop every multicast datagram sent");

  // netsweep: the network lab over a grid of injected loss.
  CLI::App* netsweep = app.add_subcommand(
      "netsweep", "distributed flights in network namespaces over a grid of injected loss");
  analysis::SweepOptions sw;
  std::string sweep_seeds;
  netsweep->add_option("--losses", sw.losses, "loss fractions (A,B,...)")->delimiter(',')
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)
      ->check(CLI::Range(0.0, 1.0));
  netsweep->add_option("--traffic", sw.traffic, "plan, state and/or command (A,B)")->delimiter(',')
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)
      ->check(CLI::IsMember({"plan", "state", "command"}));
  netsweep->add_option("--scenarios", sw.scenarios, "box and/or search")->delimiter(',')
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)
      ->check(CLI::IsMember({"box", "search"}));
  netsweep->add_option("--seeds", sweep_seeds, "FROM-TO (default 1-3)");
  netsweep->add_option("--planes", sw.planes, "planes per flight")->check(CLI::Range(1, 16))
      ->capture_default_str();
  netsweep->add_option("--duration", sw.duration, "flight time [s]")->check(CLI::Range(1.0, 1e5))
      ->capture_default_str();
  netsweep->add_option("--domain", sw.domain, "DDS domain")->check(CLI::Range(0, 232));
  netsweep->add_option("--set", sw.sets, "KEY=VALUE for every flight")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  netsweep->add_option("--out", sw.out_dir, "sweep folder (a flight already in it is kept)")
      ->required();

  // topic: what is on the bus (list, echo, hz, record), for any domain and profile.
  CLI::App* topic = app.add_subcommand("topic", "what is on the swarm's DDS bus");
  topic->require_subcommand(1);
  analysis::TopicOptions to;
  std::string echo_topic;
  std::vector<std::string> hz_topics;
  const auto bus_options = [&](CLI::App* c) {
    c->add_option("--domain", to.domain, "DDS domain")->check(CLI::Range(0, 232))
        ->capture_default_str();
    c->add_option("--profile", to.profile,
                  "DDS participant profile of the swarm (e.g. wingswarm.loopback, wingswarm.udp)");
    c->add_option("--duration", to.duration, "stop after this many seconds (0: at Ctrl-C)")
        ->check(CLI::Range(0.0, 1e7));
    c->add_option("--secure", to.secure_dir,
                  "DDS Security: the folder made by scripts/swarm_pki.sh (default: off)")
        ->check(CLI::ExistingDirectory);
    c->add_option("--identity", to.identity, "with --secure: the identity (default: recorder)");
  };
  CLI::App* topic_list = topic->add_subcommand("list", "the topics on the bus, writers, readers");
  bus_options(topic_list);
  topic_list->add_flag("--csv", to.csv, "CSV");
  CLI::App* topic_echo = topic->add_subcommand("echo", "every sample of a topic");
  bus_options(topic_echo);
  topic_echo->add_option("topic", echo_topic, "state, trajectory, command, status, clock, "
                         "rc_link_health (or rt/wingswarm/...)")->required();
  topic_echo->add_option("--id", to.id, "only this agent id")->check(CLI::NonNegativeNumber);
  topic_echo->add_flag("--csv", to.csv, "CSV: a header, then one row per sample");
  topic_echo->add_option("--count", to.count, "stop after this many samples");
  CLI::App* topic_hz = topic->add_subcommand("hz", "rate and gaps per topic and agent");
  bus_options(topic_hz);
  topic_hz->add_option("topics", hz_topics, "topics (default: all)")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  topic_hz->add_option("--id", to.id, "only this agent id")->check(CLI::NonNegativeNumber);
  topic_hz->add_option("--window", to.window, "seconds between lines")
      ->check(CLI::Range(0.05, 3600.0))
      ->capture_default_str();
  topic_hz->add_flag("--csv", to.csv, "CSV");
  CLI::App* topic_record = topic->add_subcommand(
      "record", "every topic into a run folder that wingswarm report reads");
  bus_options(topic_record);
  topic_record->add_option("--out", to.out_dir, "run folder (must not exist, or be empty)")
      ->required();
  topic_record->add_option("--config", to.config_file,
                           "the swarm's scenario file, kept as config.yaml")
      ->check(CLI::ExistingFile);

  CLI11_PARSE(app, argc, argv);

  if (view->parsed()) {
    const std::string exe = (std::filesystem::path(analysis::own_executable()).parent_path()
                                 .parent_path() / "viewer" / "wingswarm-view").string();
    std::vector<std::string> args = {exe};
    for (const std::string& a : view->remaining()) args.push_back(a);
    std::vector<char*> argv_view;
    for (std::string& a : args) argv_view.push_back(a.data());
    argv_view.push_back(nullptr);
    execv(exe.c_str(), argv_view.data());
    std::fprintf(stderr, "wingswarm view: cannot run %s: %s\n", exe.c_str(), std::strerror(errno));
    return 1;
  }

  try {
    if (topic->parsed()) {
      struct sigaction sa {};
      sa.sa_handler = on_signal;
      sigaction(SIGINT, &sa, nullptr);
      sigaction(SIGTERM, &sa, nullptr);
      if (topic_list->parsed()) return analysis::topic_list(to, stdout, g_stop);
      if (topic_echo->parsed()) return analysis::topic_echo(echo_topic, to, stdout, g_stop);
      if (topic_hz->parsed()) return analysis::topic_hz(hz_topics, to, stdout, g_stop);
      return analysis::topic_record(to, stdout, g_stop);
    }
    if (report->parsed()) {
      const std::vector<std::string> runs = analysis::expand_run_dirs(run_dirs);
      if (ro.out_dir.empty()) {
        ro.out_dir = runs.size() == 1 ? (std::filesystem::path(runs.front()) / "report").string()
                                      : std::string("report");
      }
      ro.render = !no_render;
      const analysis::ReportResult r = analysis::write_report(runs, ro);
      std::printf("wingswarm report: %zu run(s)\n  data: %s\n", r.runs, r.data_file.c_str());
      if (ro.render)
        std::printf("  markdown: %s\n  html: %s\n", r.markdown.c_str(), r.html.c_str());
      return 0;
    }
    if (paper->parsed()) {
      if (quick) {
        if (po.flights == 0) po.flights = 2;
        po.flight_duration = 5.0;
      }
      if (!seeds.empty() && !parse_range(seeds, &po.seed_from, &po.seed_to)) {
        std::fprintf(stderr, "wingswarm paper: --seeds wants FROM-TO (1 <= FROM <= TO), got %s\n",
                     seeds.c_str());
        return 2;
      }
      if (!shard.empty() && !parse_shard(shard, &po.shard_index, &po.shard_count)) {
        std::fprintf(stderr, "wingswarm paper: --shard wants k/n (1 <= k <= n), got %s\n",
                     shard.c_str());
        return 2;
      }
      po.progress = !no_progress;
      if (!status_dir.empty()) {
        std::printf("%s", analysis::study_status(status_dir).c_str());
        return 0;
      }
      if (slurm) return analysis::submit_slurm_study(po, so);
      return analysis::run_paper_study(po);
    }
    if (merge->parsed()) {
      std::printf("%s", analysis::merge_distributed_run(merge_dir).c_str());
      return 0;
    }
    if (config->parsed()) {
      const std::string yaml = analysis::scenario_file_text(config_flags.config_file,
                                                            config_flags.all_sets());
      if (config_out.empty()) {
        std::printf("%s", yaml.c_str());
      } else {
        std::ofstream f(config_out);
        if (!(f << yaml)) throw std::runtime_error("cannot write " + config_out);
      }
      return 0;
    }
    if (netloss->parsed()) {
      analysis::HostAddresses a;
      a.world = nl_world;
      std::stringstream list(nl_agents);
      for (std::string ip; std::getline(list, ip, ',');) a.agents.push_back(ip);
      a.domain = nl_domain;
      const wingswarm::agent::SwarmConfig c = wingswarm::agent::load_swarm_config(nl_config);
      c.validate();
      if (static_cast<int>(a.agents.size()) != c.scenario.planes) {
        throw std::invalid_argument("--agent-addresses gives " + std::to_string(a.agents.size()) +
                                    " addresses for " + std::to_string(c.scenario.planes) + " planes");
      }
      for (const std::string& ip : a.agents) analysis::check_ipv4(ip);
      analysis::check_ipv4(a.world);
      if (nl_agent > c.scenario.planes) {
        throw std::invalid_argument("--agent " + std::to_string(nl_agent) + " is not a plane");
      }
      std::printf("%s", analysis::host_ruleset(c.network, a, nl_agent, nl_block_multicast).c_str());
      return 0;
    }
    if (netsweep->parsed()) {
      if (!sweep_seeds.empty() && !parse_range(sweep_seeds, &sw.seed_from, &sw.seed_to)) {
        std::fprintf(stderr, "wingswarm netsweep: --seeds wants FROM-TO (1 <= FROM <= TO), got %s\n",
                     sweep_seeds.c_str());
        return 2;
      }
      struct sigaction sa {};
      sa.sa_handler = on_signal;
      sigaction(SIGINT, &sa, nullptr);
      sigaction(SIGTERM, &sa, nullptr);
      const std::string table = analysis::run_network_sweep(sw, g_stop);
      std::printf("%s\nsweep: %s/sweep.csv, %s/sweep.md\n", table.c_str(), sw.out_dir.c_str(),
                  sw.out_dir.c_str());
      return g_stop.load() ? 130 : 0;
    }
    if (steps->parsed()) {
      struct sigaction sa {};
      sa.sa_handler = on_signal;
      sigaction(SIGINT, &sa, nullptr);
      sigaction(SIGTERM, &sa, nullptr);
      return analysis::run_surface_steps(so_steps, stdout, g_stop);
    }
    if (fly->parsed()) {
      fo.config_file = fly_flags.config_file;
      fo.sets = fly_flags.all_sets();
      fo.multicast = !fly_no_multicast;
      if (fo.out_dir.empty()) {
        char stamp[32];
        const std::time_t now = std::time(nullptr);
        std::strftime(stamp, sizeof stamp, "%Y%m%dT%H%M%SZ", std::gmtime(&now));
        fo.out_dir = std::string("runs/") + stamp + "-fly";
      }
      fo.progress = !fly_no_progress;
      struct sigaction sa {};
      sa.sa_handler = on_signal;
      sigaction(SIGINT, &sa, nullptr);
      sigaction(SIGTERM, &sa, nullptr);
      const analysis::FlySummary r = analysis::fly_distributed(fo, g_stop);
      std::printf("%s", r.text.c_str());
      std::printf("run folder: %s\n", fo.out_dir.c_str());
      if (r.world_exit != 0) return 1;
      if (!fly_no_report) {
        analysis::ReportOptions rep;
        rep.out_dir = (std::filesystem::path(fo.out_dir) / "report").string();
        const analysis::ReportResult rr = analysis::write_report({fo.out_dir}, rep);
        std::printf("report: %s (Markdown: %s)\n", rr.html.c_str(), rr.markdown.c_str());
      }
      return 0;
    }
    if (flight->parsed()) {
      job.key = job.scenario + std::to_string(job.planes);
      const analysis::FlightOutcome o = analysis::fly_study_flight(job, flight_aircraft);
      std::printf("%s: %llu trials, %llu left the tube, %.1f s\n", job.dir.c_str(),
                  static_cast<unsigned long long>(o.trials),
                  static_cast<unsigned long long>(o.violations), o.wall_time);
      return 0;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "wingswarm: %s\n", e.what());
    return 1;
  }
  return 0;
}
