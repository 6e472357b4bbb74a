#pragma once
// The paper's flight metrics ("Analysis"): pairwise distances, closest-pair statistics, crossings,
// airframe collisions, altitude and geofence violations, angle of attack, tracking error and the
// per-plan tube test, and swarm energy density. Pure functions on recorded flights; no I/O.
// Positions in W [m], times on the swarm clock [s], states as in state.hpp. Functions taking a
// FlightRecord validate it first (std::invalid_argument). Time means are trapezoidal over the
// samples' times.

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <vector>

#include "wingswarm/core/airframe_contact.hpp"
#include "wingswarm/core/geofence.hpp"
#include "wingswarm/core/state.hpp"
#include "wingswarm/core/swarm_types.hpp"
#include "wingswarm/core/trajectory.hpp"

namespace wingswarm::core::metrics {

/// One plane's flown (true) path: samples at increasing times t.
struct PlaneTrack {
  AgentId plane = 0;
  std::vector<double> t;               ///< [s], strictly increasing
  std::vector<StateVector> x;          ///< true 16-state; velocity in B relative to the air
  std::vector<Eigen::Vector3d> v_W;    ///< ground velocity in W [m/s]
};

/// A flight: every plane sampled at the same times (truth.csv of a run folder).
struct FlightRecord {
  std::vector<PlaneTrack> planes;
  /// @throws std::invalid_argument naming the plane and sample unless sizes agree, times
  /// increase and all planes share one time grid.
  void validate() const;
  std::size_t samples() const { return planes.empty() ? 0 : planes.front().t.size(); }
};

/// Centre-to-centre distance of one pair (a < b, indices into FlightRecord::planes) per sample.
struct PairDistances {
  int a = 0;
  int b = 0;
  std::vector<double> distance;  ///< [m], one per sample
};
std::vector<PairDistances> pairwise_distances(const FlightRecord& flight);

/// The paper's distance table: minimum distance and the time mean of the closest pair's distance.
struct DistanceStats {
  double min_distance = 0.0;       ///< [m]; +inf with fewer than 2 planes
  double min_time = 0.0;           ///< when it occurred [s]
  int min_a = -1, min_b = -1;      ///< the pair
  double mean_closest_pair = 0.0;  ///< time mean over samples of the smallest pair distance [m];
                                   ///< +inf with fewer than 2 planes
};
DistanceStats distance_stats(const FlightRecord& flight);

inline constexpr double kCrossingEnter = 1.0;  ///< a pair within this is crossing [m]
inline constexpr double kCrossingRearm = 1.2;  ///< and counts again once beyond this [m]
/// Pairs coming within `enter` [m] (rising edges; a pair re-arms beyond `rearm` [m]). A pair
/// that starts the flight within `enter` counts once. @throws unless 0 < enter <= rearm.
std::uint64_t pair_crossings(const FlightRecord& flight, double enter = kCrossingEnter,
                             double rearm = kCrossingRearm);

/// One contact: the airframes (boxes, or the parts of shapes) of planes a and b start to
/// intersect at t.
struct Contact {
  double t = 0.0;                 ///< [s]
  int a = 0, b = 0;               ///< indices into FlightRecord::planes
  double centre_distance = 0.0;   ///< [m]
};
/// Contacts between oriented airframe boxes (counted once per contact, rising edges), in order
/// of time; boxes posed from each state's position and R_WB (frames.hpp rotation_matrix).
std::vector<Contact> collisions(const FlightRecord& flight, const AirframeBox& box);
/// The same for airframe shapes: parts intersecting (airframe_contact.hpp).
std::vector<Contact> collisions(const FlightRecord& flight, const AirframeShape& shape);

/// Altitude and geofence violations per plane (one per excursion, GeofenceMonitor); each sample
/// stands for the interval since the previous one in time_outside.
struct ViolationCounts {
  std::uint64_t altitude = 0;
  std::uint64_t geofence = 0;
  double time_outside = 0.0;  ///< [s]
};
std::vector<ViolationCounts> violations(const FlightRecord& flight, const Geofence& fence);

/// Angle of attack of a state from its air-relative body velocity: atan2(-v_z, v_x) with body z
/// up (frames.hpp) [rad].
double angle_of_attack(const StateVector& x);
/// Mean angle of attack over all planes and samples with airspeed >= min_airspeed [rad]; 0 if
/// no sample is that fast.
double mean_angle_of_attack(const FlightRecord& flight, double min_airspeed = 1.0);

/// One plan a plane flew: tracked from t0 until the next plan's t0 (or the end of the flight).
struct PlanRecord {
  AgentId plane = 0;
  std::uint32_t sequence = 0;
  HermiteTrajectory plan;  ///< starts at its switch time t0
};

/// The tube of the paper's bound ("Robust rho"): radius rho over [t0, t0 + T] and rho + epsilon
/// over (t0 + T, t0 + 2T] from the start t0 of each plan's interval.
struct TubeSettings {
  double rho = 0.35;       ///< tracking bound [m]
  double epsilon = 0.15;   ///< replanning bound [m]
  double interval = 0.2;   ///< T, the replanning interval [s]
};

/// Tracking errors ||p - p_des|| of one plane: for each sample, the distance to the plan it was
/// tracking (the newest plan with t0 <= t; samples before the first plan are skipped) [m].
/// Plans of other planes and empty plans are ignored; past its end a plan holds its last state.
std::vector<double> tracking_errors(const PlaneTrack& track, const std::vector<PlanRecord>& plans);

/// The tube test of one plan: the largest deviation of the flown path from the plan over each
/// half of the window, and whether it left the tube (the random variable X of the bound).
struct PlanDeviation {
  AgentId plane = 0;
  std::uint32_t sequence = 0;
  double t0 = 0.0;
  double max_error_first = 0.0;   ///< over [t0, t0 + T] [m]
  double max_error_second = 0.0;  ///< over (t0 + T, t0 + 2T] [m]; 0 if the flight ended
  bool complete = false;          ///< the flight covers the whole window [t0, t0 + 2T]
  bool left_tube = false;         ///< max_error_first > rho or max_error_second > rho + epsilon
                                  ///< (also for incomplete windows: only complete ones are trials)
};
/// One entry per plan of `plans` (those of this track's plane), in order of t0.
std::vector<PlanDeviation> plan_deviations(const PlaneTrack& track,
                                           const std::vector<PlanRecord>& plans,
                                           const TubeSettings& tube);

/// Empirical cumulative distribution function of a sample.
class Ecdf {
 public:
  explicit Ecdf(std::vector<double> samples);  ///< NaNs are dropped
  std::size_t size() const { return sorted_.size(); }
  /// Fraction of samples <= x.
  double operator()(double x) const;
  /// Smallest sample value v with F(v) >= q, q in (0, 1]. @throws std::invalid_argument for q
  /// outside (0, 1] or an empty sample.
  double quantile(double q) const;
  const std::vector<double>& sorted() const { return sorted_; }

 private:
  std::vector<double> sorted_;
};

/// Swarm energy density at one instant: sum(m v^2) / (2 V), V the volume of the convex hull of
/// all airframe boxes' corners (so that 3 planes in a plane still enclose a volume).
/// Our choice for the paper's "smallest convex hull enveloping the swarm": the hull of the 8
/// corners of every plane's oriented airframe box (AirframeBox at the state's position and
/// R_WB), not of the centres of mass, whose hull is flat (V = 0) for up to 3 planes or planes
/// flying level at one altitude. It makes V at least one airframe's box volume; a sample whose
/// hull has no volume (degenerate boxes) gets densities 0.
struct SwarmDensitySample {
  double t = 0.0;               ///< [s]
  double volume = 0.0;          ///< [m^3]
  double kinetic_energy = 0.0;  ///< sum(m v^2) / 2 with ground speed [J]
  double energy_density = 0.0;  ///< [J/m^3]
  double mass_density = 0.0;    ///< sum(m) / V [kg/m^3]
};
/// One sample per time of the flight; every plane has mass `mass` [kg] (@throws unless finite
/// and >= 0).
std::vector<SwarmDensitySample> swarm_energy_density(const FlightRecord& flight, double mass,
                                                     const AirframeBox& box);

/// Volume of the convex hull of points (qhull) [m^3]; 0 for fewer than 4 points or a flat set.
/// Also 0 for a set with a non-finite coordinate; never prints (qhull's messages are dropped).
double convex_hull_volume(const std::vector<Eigen::Vector3d>& points);

/// The 8 corners of an airframe box at a pose, in W [m].
std::vector<Eigen::Vector3d> airframe_corners(const AirframeBox& box, const AirframePose& pose);

/// The paper's approximate SED table entry: n agents of mass m [kg] at speed v [m/s] in a box of
/// the given dimensions [m] [J/m^3]. @throws unless agents >= 0, mass >= 0 and dims > 0.
double box_energy_density(int agents, double mass, double speed, const Eigen::Vector3d& dims);

/// Time mean and maximum of a series (empty: 0).
struct SeriesStats {
  double mean = 0.0;
  double max = 0.0;
};
SeriesStats energy_density_stats(const std::vector<SwarmDensitySample>& samples);
SeriesStats mass_density_stats(const std::vector<SwarmDensitySample>& samples);

}  // namespace wingswarm::core::metrics
