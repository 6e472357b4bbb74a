#include "wingswarm/agent/swarm_config.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "wingswarm/core/aircraft.hpp"

namespace wingswarm::agent {
namespace {

std::string temp_file(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("wingswarm_" + std::to_string(::getpid()) + "_" + name);
  std::ofstream(path) << text;
  return path.string();
}

// The error a call throws (empty if none).
template <class F>
std::string error_of(F f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(SwarmConfig, WhatToYamlWritesTheLoaderReadsBackExactly) {
  SwarmConfig c = SwarmConfig::defaults(core::default_aircraft_file());
  c.seed = 17;
  c.scenario.planes = 4;
  c.world.gust_sigma = 0.123456789012345;
  c.agent.planner.q(3) = 1.0 / 3.0;
  c.agent.planner.linear_solver = core::LinearSolver::kMumps;
  c.agent.retry_cold = false;
  const std::string text = to_yaml(c);
  const std::string path = temp_file("roundtrip.yaml", text);
  const SwarmConfig back = load_swarm_config(path);
  EXPECT_EQ(to_yaml(back), text);
  EXPECT_EQ(back.world.gust_sigma, c.world.gust_sigma);
  EXPECT_EQ(back.agent.planner.q(3), c.agent.planner.q(3));
  EXPECT_EQ(back.agent.planner.linear_solver, core::LinearSolver::kMumps);
  std::filesystem::remove(path);
}

TEST(SwarmConfig, AFileSetsOnlyWhatItNamesOnTopOfTheDefaults) {
  const std::string path = temp_file("partial.yaml", "seed: 5\nworld:\n  model_error: 0.2\n");
  const SwarmConfig c = load_swarm_config(path);
  const SwarmConfig d = SwarmConfig::defaults(core::default_aircraft_file());
  EXPECT_EQ(c.seed, 5u);
  EXPECT_EQ(c.world.model_error, 0.2);
  EXPECT_EQ(c.scenario.planes, d.scenario.planes);
  EXPECT_EQ(c.agent.planner.x_max, d.agent.planner.x_max) << "bounds from the geofence";
  std::filesystem::remove(path);
}

TEST(SwarmConfig, BadFilesAreRefusedNamingTheFileTheKeyAndTheValue) {
  const std::string typo = temp_file("typo.yaml", "wrold:\n  model_error: 0.2\n");
  EXPECT_NE(error_of([&] { load_swarm_config(typo); }).find("wrold"), std::string::npos);
  const std::string inner = temp_file("inner.yaml", "world:\n  modle_error: 0.2\n");
  EXPECT_NE(error_of([&] { load_swarm_config(inner); }).find("modle_error"), std::string::npos);
  const std::string range = temp_file("range.yaml", "scenario:\n  planes: 40\n");
  const std::string e = error_of([&] { load_swarm_config(range); });
  EXPECT_NE(e.find("planes"), std::string::npos) << e;
  EXPECT_NE(e.find("40"), std::string::npos) << e;
  EXPECT_NE(e.find(range), std::string::npos) << e;
  const std::string word = temp_file("word.yaml", "scenario:\n  name: loop\n");
  EXPECT_NE(error_of([&] { load_swarm_config(word); }).find("box, search"), std::string::npos);
  for (const auto& p : {typo, inner, range, word}) std::filesystem::remove(p);
}

TEST(SwarmConfig, SetOverridesAnyFieldAndNamesWhatIsWrong) {
  SwarmConfig c = SwarmConfig::defaults(core::default_aircraft_file());
  set_field(&c, "world.gust_sigma=0.3");
  set_field(&c, "planner.linear_solver=mumps");
  set_field(&c, "controller.tvlqr_r=[1, 2, 3, 4]");
  set_field(&c, "retry_cold=false");
  EXPECT_EQ(c.world.gust_sigma, 0.3);
  EXPECT_EQ(c.agent.planner.linear_solver, core::LinearSolver::kMumps);
  EXPECT_EQ(c.agent.controller.weights.r(3), 4.0);
  EXPECT_FALSE(c.agent.retry_cold);
  EXPECT_NE(error_of([&] { set_field(&c, "world.gusts=0.3"); }).find("world.gusts"),
            std::string::npos);
  EXPECT_NE(error_of([&] { set_field(&c, "seed=abc"); }).find("seed"), std::string::npos);
  EXPECT_NE(error_of([&] { set_field(&c, "scenario.planes=2.5"); }).find("whole"),
            std::string::npos);
  EXPECT_NE(error_of([&] { set_field(&c, "novalue"); }).find("KEY=VALUE"), std::string::npos);
  EXPECT_EQ(c.scenario.planes, 3) << "a refused value leaves the field as it was";
}

TEST(SwarmConfig, NetworkFaultsAreCheckedAgainstTheSwarm) {
  SwarmConfig c = SwarmConfig::defaults(core::default_aircraft_file());
  set_field(&c, "network.loss_plan=0.3");
  set_field(&c, "network.loss_agents=1,3");
  set_field(&c, "network.cut_agent=2");
  EXPECT_NO_THROW(c.validate());
  set_field(&c, "network.loss_agents=1,4");  // 3 planes
  EXPECT_NE(error_of([&] { c.validate(); }).find("network.loss_agents"), std::string::npos);
  set_field(&c, "network.loss_agents=all");
  set_field(&c, "network.cut_agent=5");
  EXPECT_NE(error_of([&] { c.validate(); }).find("network.cut_agent"), std::string::npos);
  set_field(&c, "network.cut_agent=0");
  EXPECT_NE(error_of([&] { set_field(&c, "network.loss_direction=sideways"); }).find("in, out, both"),
            std::string::npos);
  EXPECT_NE(error_of([&] { set_field(&c, "network.loss_state=1.5"); }).find("network.loss_state"),
            std::string::npos);
  EXPECT_NO_THROW(c.validate());
}

TEST(SwarmConfig, PlaneSetupGivesEachPlaneItsIdPatternAndPhase) {
  const SwarmConfig c = SwarmConfig::defaults(core::default_aircraft_file());
  const core::FlightModel model(core::load_aircraft(c.aircraft_file));
  const PlaneSetup a = plane_setup(c, model, 0);
  const PlaneSetup b = plane_setup(c, model, 1);
  const PlaneSetup d = plane_setup(c, model, 2);
  EXPECT_EQ(a.id, 1u);
  EXPECT_EQ(d.id, 3u);
  EXPECT_NEAR(b.altitude - a.altitude, c.scenario.altitude_step, 1e-12);
  // Three replanning phases a third of T apart, in whole control periods.
  EXPECT_NE(a.settings.controller.replan_phase, b.settings.controller.replan_phase);
  EXPECT_NE(b.settings.controller.replan_phase, d.settings.controller.replan_phase);
  // Every plane's goal clearance keeps the separation and its margin.
  EXPECT_GE(a.settings.controller.goal_clearance,
            c.agent.planner.separation + c.goal_clearance_margin - 1e-12);
  // The same call twice gives the same plane (an agent process and the simulator agree).
  const PlaneSetup again = plane_setup(c, model, 1);
  EXPECT_EQ(again.p_launch, b.p_launch);
  EXPECT_EQ(again.yaw, b.yaw);
}

}  // namespace
}  // namespace wingswarm::agent
