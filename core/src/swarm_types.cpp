#include "wingswarm/core/swarm_types.hpp"

#include "wingswarm/core/frames.hpp"

namespace wingswarm::core {

StateVector to_state_vector(const MeasuredState& s, const StateVector& actuators) {
  StateVector x = actuators;
  x.segment<3>(ix::kPx) = s.p_W;
  x.segment<3>(ix::kRoll) = s.euler_zyx;
  x.segment<3>(ix::kVx) = rotation_matrix(s.euler_zyx).transpose() * s.v_W;
  x.segment<3>(ix::kWx) = s.w_B;
  return x;
}

MeasuredState from_state_vector(AgentId agent_id, double stamp, const StateVector& x) {
  MeasuredState s;
  s.agent_id = agent_id;
  s.stamp = stamp;
  s.p_W = x.segment<3>(ix::kPx);
  s.euler_zyx = x.segment<3>(ix::kRoll);
  s.v_W = rotation_matrix(s.euler_zyx) * x.segment<3>(ix::kVx);
  s.w_B = x.segment<3>(ix::kWx);
  return s;
}

}  // namespace wingswarm::core
