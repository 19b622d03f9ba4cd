// Straight-line Cartesian motion through the controller: jog, move "line":true, the ik setting.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "controller_test.h"

namespace {

struct Tip {
  double x, y, z, pitch;
};

class Line : public ControllerTest {
 protected:
  // Where status says the tip is.
  Tip tip() {
    std::string status = reply("{\"cmd\":\"status\"}");
    Tip t{NAN, NAN, NAN, NAN};
    size_t at = status.find("\"tip\":[");
    size_t pitch = status.find("\"pitch\":");
    EXPECT_NE(at, std::string::npos) << status;
    if (at != std::string::npos && pitch != std::string::npos) {
      std::sscanf(status.c_str() + at, "\"tip\":[%lf,%lf,%lf]", &t.x, &t.y, &t.z);
      std::sscanf(status.c_str() + pitch, "\"pitch\":%lf", &t.pitch);
    }
    return t;
  }

  // Frames until an event arrives (at most `limit`), the tip's greatest distance from the
  // straight segment a -> b meanwhile in *off, the events in *events.
  void follow(const Tip &a, const Tip &b, int limit, double *off, std::vector<std::string> *events) {
    *off = 0;
    for (int i = 0; i < limit && events->empty(); i++) {
      *events = frames(1);
      Tip t = tip();
      double d[3] = {b.x - a.x, b.y - a.y, b.z - a.z}, p[3] = {t.x - a.x, t.y - a.y, t.z - a.z};
      double length2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
      double u = length2 > 0 ? (p[0] * d[0] + p[1] * d[1] + p[2] * d[2]) / length2 : 0;
      u = u < 0 ? 0 : u > 1 ? 1 : u;
      double e[3] = {p[0] - u * d[0], p[1] - u * d[1], p[2] - u * d[2]};
      *off = std::fmax(*off, std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]));
    }
  }

  void settle() { frames(600); }
};

}  // namespace

TEST_F(Line, JogMovesTheTipByTheAskedMillimetresAlongAStraightLine) {
  // From home (tip 214.8, 0, 149, pitch 30), one jog after the other.
  for (const char *jog : {"{\"cmd\":\"jog\",\"dx\":10,\"dz\":15,\"dpitch\":-10,\"id\":3}",
                          "{\"cmd\":\"jog\",\"dz\":-20,\"id\":3}", "{\"cmd\":\"jog\",\"dy\":30,\"id\":3}",
                          "{\"cmd\":\"jog\",\"dpitch\":10,\"id\":3}"}) {
    Tip before = tip();
    double dx = 0, dy = 0, dz = 0, dpitch = 0;
    std::string text(jog);
    if (text.find("\"dx\":") != std::string::npos) dx = std::atof(text.c_str() + text.find("\"dx\":") + 5);
    if (text.find("\"dy\":") != std::string::npos) dy = std::atof(text.c_str() + text.find("\"dy\":") + 5);
    if (text.find("\"dz\":") != std::string::npos) dz = std::atof(text.c_str() + text.find("\"dz\":") + 5);
    if (text.find("\"dpitch\":") != std::string::npos) dpitch = std::atof(text.c_str() + text.find("\"dpitch\":") + 9);
    Tip goal{before.x + dx, before.y + dy, before.z + dz, before.pitch + dpitch};
    EXPECT_EQ(reply(jog), "{\"ok\":true,\"id\":3}");
    EXPECT_TRUE(has(reply("{\"cmd\":\"status\"}"), "\"state\":\"moving\""));
    double off;
    std::vector<std::string> events;
    follow(before, goal, 400, &off, &events);
    ASSERT_EQ(events.size(), 1u) << jog;
    EXPECT_TRUE(has(events[0], "{\"event\":\"arrived\",\"id\":3,\"angles\":[")) << events[0];
    Tip after = tip();
    // status rounds to 0.1 mm / 0.1 deg
    EXPECT_NEAR(after.x, goal.x, 0.11) << jog;
    EXPECT_NEAR(after.y, goal.y, 0.11) << jog;
    EXPECT_NEAR(after.z, goal.z, 0.11) << jog;
    EXPECT_NEAR(after.pitch, goal.pitch, 0.11) << jog;
    EXPECT_LT(off, 0.15) << jog;  // every frame on the line (status rounding included)
  }
}

TEST_F(Line, MoveAlongALineEndsOnTheTargetAndStaysOnTheLine) {
  reply("{\"x\":120,\"y\":-60,\"z\":30,\"pitch\":80}");
  settle();
  Tip before = tip();
  EXPECT_EQ(reply("{\"x\":180,\"y\":40,\"z\":50,\"pitch\":70,\"line\":true,\"id\":9}"), "{\"ok\":true,\"id\":9}");
  double off;
  std::vector<std::string> events;
  follow(before, Tip{180, 40, 50, 70}, 600, &off, &events);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_TRUE(has(events[0], "{\"event\":\"arrived\",\"id\":9")) << events[0];
  Tip after = tip();
  EXPECT_NEAR(after.x, 180, 0.11);
  EXPECT_NEAR(after.y, 40, 0.11);
  EXPECT_NEAR(after.z, 50, 0.11);
  EXPECT_NEAR(after.pitch, 70, 0.11);
  EXPECT_LT(off, 0.15);
  // "line":false is a point move.
  EXPECT_EQ(reply("{\"x\":150,\"y\":0,\"line\":false}"), "{\"ok\":true}");
}

TEST_F(Line, AJogNeedsAStepAndStartsFromRest) {
  EXPECT_EQ(reply("{\"cmd\":\"jog\"}"), "{\"ok\":false,\"error\":\"missing_value\",\"key\":\"dx\"}");
  EXPECT_EQ(reply("{\"cmd\":\"jog\",\"dx\":\"5\"}"), "{\"ok\":false,\"error\":\"bad_value\",\"key\":\"dx\"}");
  EXPECT_EQ(reply("{\"cmd\":\"jog\",\"x\":5}"), "{\"ok\":false,\"error\":\"unknown_key\",\"key\":\"x\"}");
  EXPECT_EQ(reply("{\"x\":120,\"y\":-60,\"z\":30,\"pitch\":80}"), "{\"ok\":true}");
  frames(3);
  EXPECT_TRUE(has(reply("{\"cmd\":\"jog\",\"dz\":5}"), "\"error\":\"busy\""));
  EXPECT_TRUE(has(reply("{\"x\":150,\"y\":10,\"line\":true}"), "\"error\":\"busy\""));
  settle();
  EXPECT_EQ(reply("{\"cmd\":\"jog\",\"dz\":5}"), "{\"ok\":true}");
}

TEST_F(Line, AJogOutOfReachIsRefusedBeforeAnythingMoves) {
  EXPECT_EQ(reply("{\"x\":120,\"y\":-60,\"z\":30,\"pitch\":80}"), "{\"ok\":true}");
  settle();
  int writes = world.channel_writes;
  EXPECT_EQ(reply("{\"cmd\":\"jog\",\"dx\":400}"), "{\"ok\":false,\"error\":\"unreachable\",\"why\":\"too_far\"}");
  EXPECT_EQ(reply("{\"cmd\":\"jog\",\"dz\":-40}"), "{\"ok\":false,\"error\":\"unreachable\",\"why\":\"below_table\"}");
  // The end within reach, the straight way to it not: through the hole around the base.
  EXPECT_EQ(reply("{\"x\":40,\"y\":120,\"z\":30,\"pitch\":80,\"line\":true}"),
            "{\"ok\":false,\"error\":\"unreachable\",\"why\":\"path\"}");
  EXPECT_TRUE(frames(50).empty());
  EXPECT_EQ(world.channel_writes, writes);
}

TEST_F(Line, StopHaltsAJogWithItsStoppedEvent) {
  EXPECT_EQ(reply("{\"cmd\":\"jog\",\"dx\":-60,\"id\":4}"), "{\"ok\":true,\"id\":4}");
  frames(10);
  std::vector<std::string> out = send("{\"cmd\":\"stop\"}");
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[1], "{\"event\":\"stopped\",\"id\":4}");
  Tip held = tip();
  EXPECT_TRUE(frames(100).empty());  // no arrived for a halted jog
  Tip later = tip();
  EXPECT_EQ(held.x, later.x);
  EXPECT_TRUE(has(reply("{\"cmd\":\"status\"}"), "\"state\":\"idle\""));
}

TEST_F(Line, AJogWithoutDpitchLetsTheEndTakeAReachablePitch) {
  // The grasp pose of (120, 80): the wrist on its limit, the pitch just short of 90.
  EXPECT_EQ(reply("{\"x\":120,\"y\":80}"), "{\"ok\":true}");
  settle();
  Tip before = tip();
  // Held, the pitch cannot go up from there; asked to stay (dpitch 0), the jog is refused.
  EXPECT_EQ(reply("{\"cmd\":\"jog\",\"dz\":10,\"dpitch\":0}"), "{\"ok\":false,\"error\":\"unreachable\",\"why\":\"joint_limits\"}");
  EXPECT_EQ(reply("{\"cmd\":\"jog\",\"dz\":10}"), "{\"ok\":true}");
  std::vector<std::string> events = frames(600);
  ASSERT_EQ(events.size(), 1u);
  Tip after = tip();
  EXPECT_NEAR(after.x, before.x, 0.11);
  EXPECT_NEAR(after.y, before.y, 0.11);
  EXPECT_NEAR(after.z, before.z + 10, 0.11);
  EXPECT_LT(after.pitch, before.pitch - 1);  // tilted to reach
}

TEST_F(Line, TheIkSettingChoosesTheJacobianForPointMoves) {
  EXPECT_EQ(reply("{\"cmd\":\"get\",\"key\":\"ik\"}"), "{\"ok\":true,\"ik\":0}");
  EXPECT_TRUE(has(reply("{\"cmd\":\"set\",\"ik\":2}"), "\"error\":\"bad_value\""));
  EXPECT_EQ(reply("{\"cmd\":\"set\",\"ik\":1}"), "{\"ok\":true}");
  EXPECT_EQ(reply("{\"x\":150,\"y\":-40,\"z\":30,\"pitch\":80}"), "{\"ok\":true}");
  settle();
  Tip after = tip();
  EXPECT_NEAR(after.x, 150, 0.11);
  EXPECT_NEAR(after.y, -40, 0.11);
  EXPECT_NEAR(after.z, 30, 0.11);
  EXPECT_NEAR(after.pitch, 80, 0.11);
  // Both refuse what is out of reach before anything moves.
  EXPECT_TRUE(has(reply("{\"x\":600,\"y\":0}"), "\"why\":\"too_far\""));
  // A whole pick with the Jacobian.
  EXPECT_EQ(reply("{\"cmd\":\"pick\",\"x\":120,\"y\":80,\"id\":8}"), "{\"ok\":true,\"id\":8}");
  std::vector<std::string> events = frames(3000);
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events.back(), "{\"event\":\"pick\",\"step\":\"done\",\"id\":8}");
}
