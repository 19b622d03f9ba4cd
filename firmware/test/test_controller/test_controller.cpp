#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "controller_test.h"

namespace {

bool is_reply(const std::string &line) { return line.rfind("{\"ok\":", 0) == 0; }
bool is_event(const std::string &line) { return line.rfind("{\"event\":", 0) == 0; }

class Controller : public ControllerTest {};

}  // namespace

TEST_F(Controller, BootBannerAndHomePulsesOnce) {
  ASSERT_EQ(boot_lines.size(), 1u);
  EXPECT_EQ(boot_lines[0],
            "{\"event\":\"boot\",\"fw\":\"huepick\",\"version\":\"0.1.0\",\"settings\":\"defaults\",\"why\":\"blank\","
            "\"start\":\"home\"}");
  // Home: base 0, shoulder 0, elbow 60, wrist 60, roll 0, gripper open (60).
  EXPECT_EQ(pulses(), (std::vector<uint16_t>{1500, 1500, 2167, 833, 1500, 2167}));
  EXPECT_EQ(world.channel_writes, 6);
  EXPECT_EQ(world.channel_counts[2], 444);  // 2167 µs / 4.88
  frames(50);
  EXPECT_EQ(world.channel_writes, 6);  // an idle arm writes nothing more
}

TEST_F(Controller, MoveRepliesAtOnceAndMovesOnTheNextFrame) {
  // A short reply (its bytes are most of the answer's time at 115200 baud); the angles
  // come with the arrived event.
  EXPECT_EQ(reply("{\"x\":120,\"y\":80,\"id\":5}"), "{\"ok\":true,\"id\":5}");
  int before = world.channel_writes;
  frames(1);
  EXPECT_GT(world.channel_writes, before);  // the first new pulse, on the first frame
  std::vector<std::string> events = frames(500);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_TRUE(has(events[0], "{\"event\":\"arrived\",\"id\":5,\"angles\":[")) << events[0];
  EXPECT_TRUE(has(reply("{\"cmd\":\"status\"}"), "\"state\":\"idle\""));
}

TEST_F(Controller, ArrivedAnglesAreTheSolvedPose) {
  EXPECT_EQ(reply("<\"x\":150,\"y\":-40,\"z\":30>"), "{\"ok\":true}");
  std::vector<std::string> events = frames(500);
  ASSERT_EQ(events.size(), 1u);
  // The tip of the arrived pose is the target.
  std::string status = reply("{\"cmd\":\"status\"}");
  EXPECT_TRUE(has(status, "\"tip\":[150.0,-40.0,30.0]")) << status;
  std::string angles = status.substr(status.find("\"angles\""), status.find(']') - status.find("\"angles\"") + 1);
  EXPECT_TRUE(has(events[0], angles)) << events[0] << " vs " << angles;
}

TEST_F(Controller, EveryLineGetsExactlyOneReply) {
  const char *lines[] = {
      "{\"x\":120,\"y\":80}", "", "garbage", "{\"cmd\":\"nope\"}", "{\"x\":1}", "{\"x\":900,\"y\":0}",
      "<\"cmd\":\"status\">", "{\"cmd\":\"get\"}", "{\"cmd\":\"get\",\"key\":\"L1\"}",
      "{\"cmd\":\"set\",\"L1\":100}", "{\"cmd\":\"grip\",\"open\":false}", "{\"cmd\":\"home\"}",
      "{\"cmd\":\"stop\"}", "{\"cmd\":\"save\"}", "{\"cmd\":\"defaults\"}", "{\"cmd\":\"pick\",\"x\":120,\"y\":80}",
      "{\"cmd\":\"stop\",\"id\":9}", "\r", "{\"x\":NaN,\"y\":1}", "{\"x\":1e999,\"y\":1}"};
  for (const char *line : lines) {
    std::vector<std::string> out = send(line);
    int replies = 0;
    for (const std::string &l : out) {
      if (is_reply(l)) replies++;
      else EXPECT_TRUE(is_event(l) && !has(l, "\"ok\"")) << l;
    }
    EXPECT_EQ(replies, 1) << line;
    frames(3);
  }
}

TEST_F(Controller, BadInputChangesNothing) {
  frames(5);
  std::vector<uint16_t> before = pulses();
  int writes = world.channel_writes;
  const char *bad[] = {"{\"x\":120", "{\"x\":120,\"y\":80,\"w\":1}", "{\"x\":120,\"y\":\"80\"}",
                       "{\"x\":1e40,\"y\":0}", "{\"x\":2000,\"y\":0}", "{\"x\":120,\"y\":80,\"z\":-20}",
                       "{\"cmd\":\"set\",\"L1\":100,\"bogus\":1}", "{\"cmd\":\"set\",\"L1\":-5}",
                       "{\"cmd\":\"grip\",\"open\":2}", "{\"cmd\":\"pick\",\"x\":900,\"y\":0}", "[]", "}{"};
  for (const char *line : bad) {
    std::string r = reply(line);
    EXPECT_TRUE(has(r, "{\"ok\":false,\"error\":\"")) << line << " -> " << r;
    frames(5);
  }
  EXPECT_EQ(pulses(), before);
  EXPECT_EQ(world.channel_writes, writes);
  EXPECT_TRUE(has(reply("{\"cmd\":\"get\",\"key\":\"L1\"}"), "\"L1\":105"));
}

TEST_F(Controller, UnreachableSaysWhy) {
  EXPECT_EQ(reply("{\"x\":900,\"y\":0,\"id\":3}"), "{\"ok\":false,\"id\":3,\"error\":\"unreachable\",\"why\":\"too_far\"}");
  EXPECT_TRUE(has(reply("{\"x\":120,\"y\":80,\"z\":-10}"), "\"why\":\"below_table\""));
}

TEST_F(Controller, OverlongLineIsAnsweredOnceAndTheNextLineWorks) {
  std::string longline = "{\"x\":" + std::string(300, '1') + ",\"y\":1}";
  EXPECT_EQ(reply(longline), "{\"ok\":false,\"error\":\"line_too_long\"}");
  EXPECT_TRUE(has(reply("{\"cmd\":\"status\"}"), "\"ok\":true"));
}

TEST_F(Controller, GarbageBurstsGetOneReplyPerLine) {
  std::mt19937 random(99);
  for (int burst = 0; burst < 200; burst++) {
    // Line endings as the framer counts them: a CR, an LF, a CRLF one.
    int newlines = 0;
    int length = random() % 400;
    uint8_t last = 0;
    for (int i = 0; i < length; i++) {
      uint8_t byte = (uint8_t)(random() % 256);
      if (random() % 40 == 0) byte = random() % 2 ? '\n' : '\r';
      if (byte == '\r' || (byte == '\n' && last != '\r')) newlines++;
      controller_receive(byte);
      last = byte;
      if (i % 50 == 0) controller_tick();
    }
    controller_receive('\r');
    controller_receive('\n');
    newlines++;
    int replies = 0;
    for (const std::string &l : world.take_lines()) replies += is_reply(l) ? 1 : 0;
    ASSERT_EQ(replies, newlines) << burst;
  }
  EXPECT_TRUE(has(reply("{\"cmd\":\"status\"}"), "\"ok\":true"));
}

TEST_F(Controller, StatusReportsStateAnglesPulsesGrip) {
  std::string r = reply("{\"cmd\":\"status\",\"id\":1}");
  // The tip of the home pose: reach 105 sin 0 + 98 sin 60 + 150 sin 120, height 70 + 105 + 49 - 75.
  EXPECT_EQ(r, "{\"ok\":true,\"id\":1,\"state\":\"idle\",\"angles\":[0.0,0.0,60.0,60.0],"
               "\"tip\":[214.8,0.0,149.0],\"pitch\":30.0,\"pulses\":[1500,1500,2167,833,1500,2167],\"grip\":\"open\"}");
  reply("{\"cmd\":\"grip\",\"open\":false}");
  frames(2);
  EXPECT_TRUE(has(reply("{\"cmd\":\"status\"}"), "\"state\":\"moving\""));
  frames(300);
  EXPECT_TRUE(has(reply("{\"cmd\":\"status\"}"), "\"pulses\":[1500,1500,2167,833,1500,1500],\"grip\":\"closed\""));
}

TEST_F(Controller, RetargetDuringAMoveOnlyReportsTheLastArrival) {
  reply("{\"x\":120,\"y\":80,\"id\":1}");
  frames(10);
  reply("{\"x\":150,\"y\":-50,\"id\":2}");
  std::vector<std::string> events = frames(600);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_TRUE(has(events[0], "\"id\":2")) << events[0];
}

TEST_F(Controller, BusyRules) {
  reply("{\"x\":120,\"y\":80}");
  frames(2);
  EXPECT_TRUE(has(reply("{\"cmd\":\"set\",\"L1\":100}"), "\"error\":\"busy\""));
  EXPECT_TRUE(has(reply("{\"cmd\":\"save\"}"), "\"error\":\"busy\""));
  EXPECT_TRUE(has(reply("{\"cmd\":\"defaults\"}"), "\"error\":\"busy\""));
  EXPECT_TRUE(has(reply("{\"cmd\":\"get\",\"key\":\"L1\"}"), "\"ok\":true"));
  frames(600);
  EXPECT_TRUE(has(reply("{\"cmd\":\"pick\",\"x\":120,\"y\":80,\"id\":4}"), "{\"ok\":true,\"id\":4}"));
  frames(2);
  for (const char *line : {"{\"x\":120,\"y\":80}", "{\"cmd\":\"pick\",\"x\":120,\"y\":80}", "{\"cmd\":\"home\"}",
                           "{\"cmd\":\"grip\",\"open\":true}", "{\"cmd\":\"set\",\"L1\":100}",
                           "{\"cmd\":\"defaults\"}", "{\"cmd\":\"save\"}"}) {
    EXPECT_TRUE(has(reply(line), "\"error\":\"busy\"")) << line;
  }
  EXPECT_TRUE(has(reply("{\"cmd\":\"status\"}"), "\"state\":\"picking\""));
  EXPECT_TRUE(has(reply("{\"cmd\":\"get\"}"), "\"ok\":true"));
}

TEST_F(Controller, PickReportsEveryStepWithItsId) {
  EXPECT_EQ(reply("{\"cmd\":\"pick\",\"x\":120,\"y\":80,\"id\":8}"), "{\"ok\":true,\"id\":8}");
  std::vector<std::string> events = frames(3000);
  std::vector<std::string> expected;
  for (const char *step : {"open", "hover", "descend", "close", "lift", "carry", "lower", "release", "raise",
                           "home", "done"}) {
    expected.push_back(std::string("{\"event\":\"pick\",\"step\":\"") + step + "\",\"id\":8}");
  }
  EXPECT_EQ(events, expected);
  EXPECT_TRUE(has(reply("{\"cmd\":\"status\"}"), "\"state\":\"idle\""));
}

TEST_F(Controller, UnreachablePickIsRefusedBeforeAnythingMoves) {
  reply("{\"cmd\":\"set\",\"plate_x\":900}");
  frames(100);
  int writes = world.channel_writes;
  EXPECT_TRUE(has(reply("{\"cmd\":\"pick\",\"x\":120,\"y\":80}"), "\"error\":\"unreachable\""));
  EXPECT_TRUE(frames(100).empty());
  EXPECT_EQ(world.channel_writes, writes);
}

TEST_F(Controller, StopHaltsAPickAtOnce) {
  reply("{\"cmd\":\"pick\",\"x\":120,\"y\":80,\"id\":6}");
  frames(60);
  std::vector<std::string> out = send("{\"cmd\":\"stop\",\"id\":7}");
  ASSERT_EQ(out.size(), 2u);
  EXPECT_TRUE(has(out[0], "{\"ok\":true,\"id\":7,\"angles\":[")) << out[0];
  EXPECT_EQ(out[1], "{\"event\":\"stopped\",\"id\":6}");
  std::vector<uint16_t> held = pulses();
  frames(5);  // the output slows down within the acceleration limit, onto the pose
  EXPECT_EQ(pulses(), held);
  int writes = world.channel_writes;
  EXPECT_TRUE(frames(200).empty());
  EXPECT_EQ(pulses(), held);
  EXPECT_EQ(world.channel_writes, writes);
  EXPECT_TRUE(has(reply("{\"cmd\":\"status\"}"), "\"state\":\"idle\""));
}

TEST_F(Controller, StopHaltsAMoveAndIdleStopHasNoEvent) {
  reply("{\"x\":120,\"y\":80,\"id\":2}");
  frames(10);
  std::vector<std::string> out = send("{\"cmd\":\"stop\"}");
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[1], "{\"event\":\"stopped\",\"id\":2}");
  EXPECT_TRUE(frames(100).empty());  // no arrived for a halted move
  EXPECT_EQ(send("{\"cmd\":\"stop\"}").size(), 1u);
}

TEST_F(Controller, SetGetSaveAndReboot) {
  EXPECT_EQ(reply("{\"cmd\":\"set\",\"L1\":110.5,\"arm_x\":-40,\"id\":2}"), "{\"ok\":true,\"id\":2}");
  EXPECT_EQ(reply("{\"cmd\":\"get\",\"key\":\"L1\"}"), "{\"ok\":true,\"L1\":110.5}");
  EXPECT_EQ(reply("{\"cmd\":\"get\",\"key\":\"shoulder_us_deg\"}"), "{\"ok\":true,\"shoulder_us_deg\":-11.11}");
  EXPECT_EQ(reply("{\"cmd\":\"get\",\"key\":\"nope\"}"), "{\"ok\":false,\"error\":\"unknown_key\",\"key\":\"nope\"}");
  std::string all = reply("{\"cmd\":\"get\"}");
  for (const char *key : {"\"L1\":110.5", "\"L2\":98", "\"L3\":150", "\"base_h\":70", "\"arm_x\":-40",
                          "\"arm_y\":0", "\"arm_yaw\":0", "\"pca_addr\":64", "\"grip_ch\":5"}) {
    EXPECT_TRUE(has(all, key)) << key;
  }
  EXPECT_EQ(reply("{\"cmd\":\"save\"}"), "{\"ok\":true}");
  boot(false);
  ASSERT_EQ(boot_lines.size(), 1u);
  EXPECT_TRUE(has(boot_lines[0], "\"settings\":\"eeprom\",\"slot\":0,")) << boot_lines[0];
  EXPECT_EQ(reply("{\"cmd\":\"get\",\"key\":\"arm_x\"}"), "{\"ok\":true,\"arm_x\":-40}");
  EXPECT_EQ(reply("{\"cmd\":\"defaults\"}"), "{\"ok\":true}");
  EXPECT_EQ(reply("{\"cmd\":\"get\",\"key\":\"arm_x\"}"), "{\"ok\":true,\"arm_x\":0}");
  world.eeprom[20] ^= 0x10;
  boot(false);
  EXPECT_TRUE(has(boot_lines[0], "\"settings\":\"defaults\",\"why\":\"bad_crc\"")) << boot_lines[0];
}

// The "tip":[x,y,z] of a status reply.
static std::vector<double> status_tip(const std::string &status) {
  std::vector<double> tip;
  size_t at = status.find("\"tip\":[");
  if (at == std::string::npos) return tip;
  const char *text = status.c_str() + at + 7;
  for (int i = 0; i < 3; i++) {
    char *end;
    tip.push_back(std::strtod(text, &end));
    text = end + 1;  // past the comma
  }
  return tip;
}

TEST_F(Controller, GeometrySettingsTakeEffectAtOnceAndAfterDefaults) {
  const std::vector<double> home = status_tip(reply("{\"cmd\":\"status\"}"));
  ASSERT_EQ(home.size(), 3u);
  // The base moves 40 mm along x and the shoulder 10 mm up: the same angles put the tip there.
  EXPECT_EQ(reply("{\"cmd\":\"set\",\"arm_x\":-40,\"base_h\":80}"), "{\"ok\":true}");
  std::vector<double> moved = status_tip(reply("{\"cmd\":\"status\"}"));
  ASSERT_EQ(moved.size(), 3u);
  EXPECT_NEAR(moved[0], home[0] - 40.0, 0.11);
  EXPECT_NEAR(moved[1], home[1], 0.11);
  EXPECT_NEAR(moved[2], home[2] + 10.0, 0.11);
  // A move is solved in the new geometry: its arm lands on the asked point.
  EXPECT_EQ(reply("{\"x\":100,\"y\":20,\"z\":30}"), "{\"ok\":true}");
  frames(400);
  std::vector<double> there = status_tip(reply("{\"cmd\":\"status\"}"));
  ASSERT_EQ(there.size(), 3u);
  EXPECT_NEAR(there[0], 100.0, 0.11);
  EXPECT_NEAR(there[1], 20.0, 0.11);
  EXPECT_NEAR(there[2], 30.0, 0.11);
  // Back to the defaults: the pose is the same, the tip where the default geometry puts it.
  EXPECT_EQ(reply("{\"cmd\":\"defaults\"}"), "{\"ok\":true}");
  std::vector<double> back = status_tip(reply("{\"cmd\":\"status\"}"));
  ASSERT_EQ(back.size(), 3u);
  EXPECT_NEAR(back[0], 100.0 + 40.0, 0.11);
  EXPECT_NEAR(back[1], 20.0, 0.11);
  EXPECT_NEAR(back[2], 30.0 - 10.0, 0.11);
}

TEST_F(Controller, SetOfUnknownKeyAppliesNothing) {
  EXPECT_EQ(reply("{\"cmd\":\"set\",\"L1\":120,\"L9\":1}"), "{\"ok\":false,\"error\":\"unknown_key\",\"key\":\"L9\"}");
  EXPECT_EQ(reply("{\"cmd\":\"set\",\"L1\":120,\"L2\":1000}"), "{\"ok\":false,\"error\":\"bad_value\",\"key\":\"L2\"}");
  EXPECT_EQ(reply("{\"cmd\":\"get\",\"key\":\"L1\"}"), "{\"ok\":true,\"L1\":105}");
}

TEST_F(Controller, CalibrationChangesTheWrittenPulseButNeverLeavesTheRange) {
  // Home elbow 60 deg is 2167 µs: a range without it is refused, nothing changes.
  EXPECT_EQ(reply("{\"cmd\":\"set\",\"elbow_max\":2000}"),
            "{\"ok\":false,\"error\":\"bad_value\",\"why\":\"pulse_outside_range\",\"key\":\"elbow_max\"}");
  EXPECT_EQ(pulses()[2], 2167);
  EXPECT_TRUE(has(reply("{\"cmd\":\"joint\",\"joint\":\"elbow\",\"deg\":40}"), "\"ok\":true"));
  frames(100);
  EXPECT_EQ(reply("{\"cmd\":\"set\",\"elbow_max\":2000}"), "{\"ok\":true}");
  EXPECT_TRUE(has(reply("{\"cmd\":\"joint\",\"joint\":2,\"deg\":60}"), "\"why\":\"pulse_range\""));
  reply("{\"cmd\":\"home\"}");
  frames(100);
  EXPECT_EQ(pulses()[2], 2000);  // 2167 µs, clamped
  EXPECT_EQ(world.channel_counts[2], 409);  // 1995.92 µs: 410 counts would be 2000.80
}

TEST_F(Controller, MissingBoardGivesAFaultEventAndRecovers) {
  world.reset();
  world.i2c_present = false;
  controller_io io = world.io();
  controller_init(&io);
  std::vector<std::string> lines = world.take_lines();
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[1], "{\"event\":\"fault\",\"error\":\"pwm_i2c\"}");
  EXPECT_TRUE(controller_pwm_fault());
  EXPECT_EQ(reply("{\"x\":120,\"y\":80}"), "{\"ok\":false,\"error\":\"pwm_fault\"}");
  EXPECT_TRUE(has(reply("{\"cmd\":\"status\"}"), "\"ok\":true"));
  world.i2c_present = true;
  frames(CONTROLLER_FAULT_RETRY_FRAMES + 1);
  EXPECT_FALSE(controller_pwm_fault());
  EXPECT_EQ(world.channel_counts.size(), 6u);  // all channels written again
  EXPECT_TRUE(has(reply("{\"x\":120,\"y\":80}"), "\"ok\":true"));
}

TEST_F(Controller, BoardLostMidMoveStopsTheArmWithOneFaultEvent) {
  reply("{\"x\":120,\"y\":80}");
  frames(5);
  world.i2c_present = false;
  std::vector<std::string> events = frames(20);
  // The move ends first, then the fault is reported.
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[0], "{\"event\":\"stopped\",\"why\":\"pwm_fault\"}");
  EXPECT_EQ(events[1], "{\"event\":\"fault\",\"error\":\"pwm_i2c\"}");
  EXPECT_TRUE(has(reply("{\"cmd\":\"status\"}"), "\"state\":\"idle\""));
}

TEST_F(Controller, WrongBoardAddressFaults) {
  reply("{\"cmd\":\"set\",\"pca_addr\":66}");
  reply("{\"cmd\":\"save\"}");
  boot(false);
  frames(1);
  EXPECT_TRUE(controller_pwm_fault());
}
