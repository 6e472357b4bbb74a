#include "run_folder_reader.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "wingswarm/core/flight_model.hpp"

namespace wingswarm::analysis {
namespace {
namespace fs = std::filesystem;

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& x : v) s += (s.empty() ? "" : ",") + x;
  return s;
}

// A small, valid run folder: 2 planes, 4 truth samples, one 3-knot plan of plane 1.
class RunFolderReader : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (fs::temp_directory_path() /
            ("wingswarm_reader_test_" +
             std::string(::testing::UnitTest::GetInstance()->current_test_info()->name())))
               .string();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    write("config.yaml", "aircraft_file: " + core::default_aircraft_file() +
                             "\nseed: 4\nscenario:\n  name: box\n  planes: 2\n  duration: 0.08\n"
                             "controller:\n  replan_interval: 0.2\n  tube_radius: 0.35\n"
                             "geofence:\n  center: [0, 0]\n  size_x: 8\n  size_y: 8\n"
                             "  z_min: 0.5\n  z_max: 4\n");
    std::ostringstream truth;
    truth << "t,plane," << join(state_columns()) << ",vx_W,vy_W,vz_W,wind_x,wind_y,wind_z\n";
    for (int i = 1; i <= 4; ++i) {
      for (int plane = 1; plane <= 2; ++plane) truth << truth_row(0.02 * i, plane) << '\n';
    }
    write("truth.csv", truth.str());
    write("plans.csv",
          "t_request,plane,t0,status,usable,overrun\n0,1,0.02,0,1,0\n0,2,0.02,4,0,1\n");
    write("events.csv",
          "t,plane,other,event,value\n0.02,1,0,1,0\n0.03,1,2,8,0.7\n0.04,1,2,2,0.5\n"
          "0.06,2,0,3,0.4\n");
    std::ostringstream knots;
    knots << "plane,sequence,t0,k,t," << join(state_columns())
          << ",u_aileron_rate,u_elevator_rate,u_rudder_rate,u_throttle\n";
    for (int k = 0; k < 3; ++k) knots << knot_row(k, 0.02 + 0.1 * k) << '\n';
    write("plan_knots.csv", knots.str());
  }
  void TearDown() override { fs::remove_all(dir_); }

  static std::string truth_row(double t, int plane) {
    std::ostringstream r;
    r << t << ',' << plane << ',' << 4.0 * t << ',' << plane << ",2,0,0,0,0,0,0,0.4,4,0,0,0,0,0,"
      << "4,0,0,0.1,0,0";
    return r.str();
  }
  static std::string knot_row(int k, double t) {
    std::ostringstream r;
    r << "1,1,0.02," << k << ',' << t << ',' << 4.0 * t << ",1,2,0,0,0,0,0,0,0.4,4,0,0,0,0,0,"
      << "0,0,0,0.2";
    return r.str();
  }
  void write(const std::string& file, const std::string& text) const {
    std::ofstream(fs::path(dir_) / file) << text;
  }
  std::string read_error() const {
    try {
      read_run_folder(dir_);
    } catch (const std::exception& e) {
      return e.what();
    }
    return "";
  }
  std::string dir_;
};

TEST_F(RunFolderReader, ReadsTruthIntoOneTrackPerPlaneOnOneTimeGrid) {
  const RunFolder run = read_run_folder(dir_);
  EXPECT_EQ(run.config.key(), "box2");
  EXPECT_EQ(run.config.seed, 4u);
  EXPECT_DOUBLE_EQ(run.config.replan_interval, 0.2);
  ASSERT_EQ(run.flight.planes.size(), 2u);
  EXPECT_NO_THROW(run.flight.validate());
  EXPECT_EQ(run.flight.planes[0].plane, 1u);
  EXPECT_EQ(run.flight.planes[1].plane, 2u);
  ASSERT_EQ(run.flight.samples(), 4u);
  EXPECT_DOUBLE_EQ(run.flight.planes[1].t[3], 0.08);
  EXPECT_DOUBLE_EQ(run.flight.planes[1].x[3](core::ix::kPy), 2.0);
  EXPECT_DOUBLE_EQ(run.flight.planes[0].x[2](core::ix::kVx), 4.0);
  EXPECT_DOUBLE_EQ(run.flight.planes[0].v_W[0].x(), 4.0);
  EXPECT_EQ(run.aircraft.span, 0.61);
}

TEST_F(RunFolderReader, RebuildsPlansAsTheCollocationCubicWithModelRates) {
  const RunFolder run = read_run_folder(dir_);
  ASSERT_EQ(run.plans.size(), 1u);
  const core::HermiteTrajectory& plan = run.plans[0].plan;
  EXPECT_EQ(run.plans[0].plane, 1u);
  EXPECT_EQ(run.plans[0].sequence, 1u);
  EXPECT_DOUBLE_EQ(plan.start_time(), 0.02);
  EXPECT_NEAR(plan.time_step(), 0.1, 1e-12);
  EXPECT_EQ(plan.intervals(), 2);
  EXPECT_NEAR(plan.state(0.12)(core::ix::kPx), 0.48, 1e-12);
  const core::FlightModel model(run.aircraft);
  const core::StateVector expected = model.f(plan.knot_states()[1], plan.knot_inputs()[1]);
  EXPECT_TRUE(plan.knot_rates()[1].isApprox(expected));
}

TEST_F(RunFolderReader, CountsSolvesOverrunsAndSimulatorEvents) {
  const RunFolder run = read_run_folder(dir_);
  EXPECT_EQ(run.counts.solves, 2u);
  EXPECT_EQ(run.counts.usable, 1u);
  EXPECT_EQ(run.counts.failed, 1u);
  EXPECT_EQ(run.counts.overruns, 1u);
  EXPECT_EQ(run.counts.sim_collisions, 1u);
  EXPECT_EQ(run.counts.sim_hull_contacts, 1u);
  EXPECT_EQ(run.counts.sim_altitude, 1u);
  EXPECT_EQ(run.counts.wall_time, 0.0);  // no summary.yaml: an interrupted run
}

TEST_F(RunFolderReader, TrackingFlagsOfCommandsLandOnTheTruthSamples) {
  EXPECT_TRUE(read_run_folder(dir_).tracking.empty());  // no commands.csv: none
  write("commands.csv",
        "t,plane,mode,tracking,tracking_error\n0.02,1,0,0,nan\n0.04,1,1,1,0.1\n"
        "0.04,2,1,1,0.2\n0.08,2,2,0,nan\n0.08,9,1,1,0\n");
  const RunFolder run = read_run_folder(dir_);
  ASSERT_EQ(run.tracking.size(), 2u);
  EXPECT_EQ(run.tracking[0], (std::vector<bool>{false, true, false, false}));
  EXPECT_EQ(run.tracking[1], (std::vector<bool>{false, true, false, false}));
}

TEST_F(RunFolderReader, AMissingFileIsNamed) {
  for (const std::string file : {"plan_knots.csv", "truth.csv", "config.yaml", "events.csv"}) {
    SetUp();
    fs::remove(fs::path(dir_) / file);
    const std::string e = read_error();
    EXPECT_NE(e.find("missing " + file), std::string::npos) << e;
    EXPECT_NE(e.find(dir_), std::string::npos) << e;
  }
}

TEST_F(RunFolderReader, AMissingFolderIsNamed) {
  fs::remove_all(dir_);
  EXPECT_NE(read_error().find(dir_ + ": not a folder"), std::string::npos);
}

TEST_F(RunFolderReader, AMissingTruthColumnNamesFileAndColumn) {
  write("truth.csv", "t,plane,x\n0.02,1,0\n");
  const std::string e = read_error();
  EXPECT_NE(e.find("truth.csv:1: missing column 'y'"), std::string::npos) << e;
}

TEST_F(RunFolderReader, ANanStateInTruthNamesLineAndColumnButNanWindIsAccepted) {
  std::ostringstream truth;
  truth << "t,plane," << join(state_columns()) << ",vx_W,vy_W,vz_W,wind_x,wind_y,wind_z\n"
        << truth_row(0.02, 1) << '\n';
  std::string bad = truth_row(0.04, 1);
  const std::string nan_wind = bad.substr(0, bad.rfind(',')) + ",nan";
  truth << nan_wind << '\n';
  write("truth.csv", truth.str());
  EXPECT_NO_THROW(read_run_folder(dir_));

  std::ostringstream broken;
  broken << "t,plane," << join(state_columns()) << ",vx_W,vy_W,vz_W,wind_x,wind_y,wind_z\n"
         << truth_row(0.02, 1) << '\n'
         << "0.04,1,0.16,1,nan" << truth_row(0.04, 1).substr(std::string("0.04,1,0.16,1,2").size())
         << '\n';
  write("truth.csv", broken.str());
  const std::string e = read_error();
  EXPECT_NE(e.find("truth.csv:3:5 (column 'z'): must be finite"), std::string::npos) << e;
}

TEST_F(RunFolderReader, PlanesOnDifferentTimeGridsAreRejected) {
  std::ostringstream truth;
  truth << "t,plane," << join(state_columns()) << ",vx_W,vy_W,vz_W,wind_x,wind_y,wind_z\n"
        << truth_row(0.02, 1) << '\n'
        << truth_row(0.03, 2) << '\n';
  write("truth.csv", truth.str());
  EXPECT_NE(read_error().find("one time grid"), std::string::npos);
}

TEST_F(RunFolderReader, TimeGoingBackwardsNamesTheLine) {
  std::ostringstream truth;
  truth << "t,plane," << join(state_columns()) << ",vx_W,vy_W,vz_W,wind_x,wind_y,wind_z\n"
        << truth_row(0.04, 1) << '\n'
        << truth_row(0.02, 1) << '\n';
  write("truth.csv", truth.str());
  const std::string e = read_error();
  EXPECT_NE(e.find("truth.csv:3:1 (column 't'): time does not increase"), std::string::npos) << e;
}

TEST_F(RunFolderReader, UnevenlySpacedKnotsNameTheLine) {
  std::ostringstream knots;
  knots << "plane,sequence,t0,k,t," << join(state_columns())
        << ",u_aileron_rate,u_elevator_rate,u_rudder_rate,u_throttle\n"
        << knot_row(0, 0.02) << '\n'
        << knot_row(1, 0.15) << '\n'
        << knot_row(2, 0.22) << '\n';
  write("plan_knots.csv", knots.str());
  const std::string e = read_error();
  EXPECT_NE(e.find("plan_knots.csv:3:5 (column 't'): knots are not evenly spaced"),
            std::string::npos)
      << e;
}

TEST_F(RunFolderReader, APlanOfOneKnotNamesTheLine) {
  std::ostringstream knots;
  knots << "plane,sequence,t0,k,t," << join(state_columns())
        << ",u_aileron_rate,u_elevator_rate,u_rudder_rate,u_throttle\n"
        << knot_row(0, 0.02) << '\n';
  write("plan_knots.csv", knots.str());
  EXPECT_NE(read_error().find("plan_knots.csv:2:4 (column 'k'): a plan needs at least 2 knots"),
            std::string::npos);
}

TEST_F(RunFolderReader, APlaneNumberThatIsNoWholeNumberNamesTheLine) {
  std::ostringstream knots;
  knots << "plane,sequence,t0,k,t," << join(state_columns())
        << ",u_aileron_rate,u_elevator_rate,u_rudder_rate,u_throttle\n"
        << "-1" << knot_row(0, 0.02).substr(1) << '\n';
  write("plan_knots.csv", knots.str());
  EXPECT_NE(read_error().find("plan_knots.csv:2:1 (column 'plane'): not a plane number"),
            std::string::npos);
  std::ostringstream truth;
  truth << "t,plane," << join(state_columns()) << ",vx_W,vy_W,vz_W,wind_x,wind_y,wind_z\n"
        << "0.02,1.5" << truth_row(0.02, 1).substr(6) << '\n';
  write("truth.csv", truth.str());
  EXPECT_NE(read_error().find("truth.csv:2:2 (column 'plane'): not a plane number"),
            std::string::npos)
      << read_error();
}

TEST_F(RunFolderReader, ABadNumberInConfigNamesTheKey) {
  write("config.yaml", "seed: 1\nscenario:\n  name: box\n  planes: 2\n  duration: soon\n");
  const std::string e = read_error();
  EXPECT_NE(e.find("config.yaml"), std::string::npos) << e;
  EXPECT_NE(e.find("duration"), std::string::npos) << e;
}

}  // namespace
}  // namespace wingswarm::analysis
