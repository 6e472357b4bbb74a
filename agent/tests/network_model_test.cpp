// What an agent measures of its peers' plans (PeerLinks) and the seeded delay model of messages
// (MessageChannel) shared by the one-process simulator and an agent's receive path.

#include <gtest/gtest.h>

#include <random>

#include "wingswarm/agent/message_channel.hpp"
#include "wingswarm/agent/peer_links.hpp"
#include "wingswarm/agent/swarm_config.hpp"

namespace wingswarm::agent {
namespace {

TEST(PeerLinks, SampleGapsAreTheLinksLossAndPlanGapsThePlansMissed) {
  PeerLinks links;
  // Each plan sent twice (send counts 1 2 | 3 4 | ...); plan 2's second copy and both of plan 3's
  // are lost.
  EXPECT_EQ(links.on_plan(2, 1, 10.0, 1), PeerLinks::Arrival::kNew);
  // The copy: counted, not handed on.
  EXPECT_EQ(links.on_plan(2, 1, 10.0, 2), PeerLinks::Arrival::kCopy);
  EXPECT_EQ(links.on_plan(2, 2, 10.2, 3), PeerLinks::Arrival::kNew);
  EXPECT_EQ(links.on_plan(2, 4, 10.6, 7), PeerLinks::Arrival::kNew);
  const PeerLink* l = links.link(2);
  ASSERT_NE(l, nullptr);
  EXPECT_EQ(l->received, 4u);
  EXPECT_EQ(l->missed, 3u);  // counts 4, 5, 6
  EXPECT_DOUBLE_EQ(l->loss(), 3.0 / 7.0);
  EXPECT_EQ(l->plans, 3u);
  EXPECT_EQ(l->plans_missed, 1u);  // plan 3
  EXPECT_DOUBLE_EQ(l->plan_loss(), 1.0 / 4.0);
  // Plan 3 arrives late: reordered, not lost, and older than the plan held.
  EXPECT_EQ(links.on_plan(2, 3, 10.4, 5), PeerLinks::Arrival::kOld);
  EXPECT_EQ(l->missed, 2u);
  EXPECT_EQ(l->out_of_order, 1u);
  EXPECT_EQ(l->plans_missed, 0u);
  EXPECT_DOUBLE_EQ(l->newest_stamp, 10.6);  // a late plan does not make the peer fresher
  EXPECT_DOUBLE_EQ(l->age(11.0), 11.0 - 10.6);
  // The current plan published again after a failed solve (same number, a newer stamp) is new.
  EXPECT_EQ(links.on_plan(2, 4, 10.8, 8), PeerLinks::Arrival::kNew);
  EXPECT_EQ(links.link(3), nullptr);
}

TEST(PeerLinks, AReplayedPlanIsOldAndCounted) {
  PeerLinks links;
  ASSERT_EQ(links.on_plan(1, 7, 20.0, 13), PeerLinks::Arrival::kNew);
  ASSERT_EQ(links.on_plan(1, 8, 20.2, 15), PeerLinks::Arrival::kNew);
  // Captured plan 7 sent again, by its own sender's key, under a newer send count: still old.
  EXPECT_EQ(links.on_plan(1, 7, 20.0, 16), PeerLinks::Arrival::kOld);
  // Plan 8 re-sent with a forged older stamp: old too; its true copy is a copy.
  EXPECT_EQ(links.on_plan(1, 8, 19.9, 17), PeerLinks::Arrival::kOld);
  EXPECT_EQ(links.on_plan(1, 8, 20.2, 18), PeerLinks::Arrival::kCopy);
  EXPECT_EQ(links.link(1)->old, 2u);
  EXPECT_DOUBLE_EQ(links.link(1)->newest_stamp, 20.2);
}

TEST(MessageChannel, DrawsAreSeededAndFollowTheSettings) {
  MessageSettings s;
  s.loss = 0.3;
  s.delay = 0.05;
  s.jitter = 0.1;
  s.reorder = 0.2;
  s.reorder_hold = 0.25;
  MessageChannel a(s, random_stream(7, 2, Purpose::kMessages));
  MessageChannel b(s, random_stream(7, 2, Purpose::kMessages));
  int lost = 0, held = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const MessageChannel::Draw x = a.draw(), y = b.draw();
    ASSERT_EQ(x.lost, y.lost);
    ASSERT_EQ(x.delay, y.delay);
    if (x.lost) {
      ++lost;
      continue;
    }
    held += x.held_back ? 1 : 0;
    const double base = x.delay - (x.held_back ? s.reorder_hold : 0.0);
    ASSERT_GE(base, s.delay);
    ASSERT_LE(base, s.delay + s.jitter);
  }
  EXPECT_NEAR(lost / static_cast<double>(n), 0.3, 0.02);
  EXPECT_NEAR(held / static_cast<double>(n - lost), 0.2, 0.02);
  EXPECT_TRUE(a.active());
  EXPECT_FALSE(MessageChannel(MessageSettings{0.0, 0.0, 0.0, 0.0, 0.25}, std::mt19937_64(1)).active());
}

TEST(NetworkSettings, LossIsOnTheSelectedAgentsOnly) {
  SwarmConfig c;
  c.scenario.planes = 4;
  EXPECT_TRUE(c.network.loss_on(3));
  c.network.loss_agents = "1,3";
  EXPECT_TRUE(c.network.loss_on(1));
  EXPECT_TRUE(c.network.loss_on(3));
  EXPECT_FALSE(c.network.loss_on(2));
  EXPECT_FALSE(c.network.any_loss());
  c.network.loss_state = 0.1;
  EXPECT_TRUE(c.network.any_loss());
}

}  // namespace
}  // namespace wingswarm::agent
