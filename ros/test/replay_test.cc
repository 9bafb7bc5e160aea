// `keepout replay` on a bag written here with known stamps, against the console and the haptic
// controller run directly on the same samples. Nothing in it depends on the machine's timing: the
// bag's clock is the only clock, so the comparison is exact (to the CSV's six decimals) however
// busy the machine is. The live node's own recording is exercised in keepout_node_test.

#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "ros/node_config.h"
#include "ros/test/ros_harness.h"
#include <geometry_msgs/PoseStamped.h>
#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/Joy.h>

#include "keepout/common/error.h"
#include "keepout/console/console_session.h"
#include "keepout/haptics/haptic_controller.h"

namespace keepout::ros_node::testing {
namespace {

constexpr double kBegin = 1000.0;  // the bag's first stamp (s)
constexpr double kPlaneZ = 0.1;    // the tissue: a plane 100 mm in front of the camera
constexpr double kScale = 0.2;     // teleoperation's motion scale (the node's default)

// One input of the session, at `t` seconds after the bag's first message.
struct Event {
  enum Kind { kCameraInfo, kCloud, kMtm, kPsm, kGripper, kCoag } kind;
  double t;
  Eigen::Vector3d p{0, 0, 0};  // kMtm, kPsm: position; kGripper: x = angle; kCoag: x = button
};

// The scripted session. The first message is at 0; every later one falls between two ticks of the
// 1 kHz loop (poses half a period past a tick, pedals and the gripper a quarter, clouds three
// quarters), so that which tick first sees it is never a question of rounding, and no two
// messages on different topics share a stamp (a bag does not order those).
//   0.1 s     pointer pedal (press, release)
//   0.2-1.6 s the master goes to the rectangle's corner, closes the gripper, traces
//             (40, 30)-(120, 90) px, opens it: the lasso closes and the area is armed
//   1.7-1.9 s the tool (at z = 90 mm, the image centre) pushes 2 mm into the plane; holds
//   2.4-2.6 s pushes to 5 mm (the 4 N cap); 2.80-2.86 s no tool pose (the watchdog's 25 ms pass)
//   3.1 s     one non-finite tool pose
//   3.2-3.5 s out again to 3 mm in front of the plane; holds to 3.8 s
// The master streams at 1 kHz throughout, the tool with it (offset + scale x master, as the
// dVRK's teleoperation moves it) once the area is armed; clouds come at 10 Hz.
std::vector<Event> Script() {
  std::vector<Event> e;
  e.push_back({Event::kCameraInfo, 0.0});
  const auto at = [](int ms) { return ms * 1e-3 + 0.0005; };
  const auto quarter = [](int ms) { return ms * 1e-3 + 0.00025; };
  for (int ms = 0; ms < 3800; ms += 100) {
    e.push_back({Event::kCameraInfo, ms * 1e-3 + 0.0007});
    e.push_back({Event::kCloud, ms * 1e-3 + 0.00075});
  }
  e.push_back({Event::kCoag, quarter(100), {1, 0, 0}});
  e.push_back({Event::kCoag, quarter(150), {0, 0, 0}});
  e.push_back({Event::kGripper, quarter(400), {0.1, 0, 0}});
  e.push_back({Event::kGripper, quarter(1600), {0.6, 0, 0}});

  // The master's path while drawing (its base frame; the pointer follows it absolutely).
  // HRSV (x to the operator's left): the right hand at the workspace's centre.
  const Eigen::Vector3d start(-0.2, 0.065, 0);
  const Eigen::Vector3d c[] = {FakeDvrk::MtmForPixel(40, 30), FakeDvrk::MtmForPixel(120, 30),
                               FakeDvrk::MtmForPixel(120, 90), FakeDvrk::MtmForPixel(40, 90)};
  struct Leg {
    int from_ms, to_ms;
    Eigen::Vector3d a, b;
  };
  const std::vector<Leg> draw = {{200, 400, start, c[0]},
                                 {400, 700, c[0], c[1]},
                                 {700, 1000, c[1], c[2]},
                                 {1000, 1300, c[2], c[3]},
                                 {1300, 1600, c[3], c[0]}};
  const auto lerp = [](const Leg& l, int ms) {
    const double s = std::clamp((ms - l.from_ms) / double(l.to_ms - l.from_ms), 0.0, 1.0);
    return l.a + s * (l.b - l.a);
  };
  // The tool's depth after the area is armed (camera frame; x = y = 0).
  const std::vector<Leg> push = {{1700, 1900, {0, 0, 0.090}, {0, 0, 0.102}},
                                 {2400, 2600, {0, 0, 0.102}, {0, 0, 0.105}},
                                 {3200, 3500, {0, 0, 0.105}, {0, 0, 0.097}}};
  const Eigen::Vector3d tool0(0, 0, 0.090);
  for (int ms = 0; ms < 3800; ++ms) {
    Eigen::Vector3d mtm = start, tool = tool0;
    for (const Leg& l : draw)
      if (ms >= l.from_ms) mtm = lerp(l, ms);
    for (const Leg& l : push)
      if (ms >= l.from_ms) tool = lerp(l, ms);
    if (ms >= 1700) mtm = c[0] + (tool - tool0) / kScale;  // the hand now moves the tool
    e.push_back({Event::kMtm, at(ms), mtm});
    if (ms >= 2800 && ms < 2860) continue;  // the tool's stream stalls
    if (ms == 3100) tool = Eigen::Vector3d::Constant(NAN);
    e.push_back({Event::kPsm, at(ms), tool});
  }
  std::stable_sort(e.begin(), e.end(), [](const Event& a, const Event& b) { return a.t < b.t; });
  return e;
}

// How the recorder received the arm's messages: `lag(t)` after they were sent, with the dVRK's
// clock `clock_behind_s` behind the recorder's. Clouds and camera_infos arrive on time.
struct Recorder {
  double clock_behind_s = 0;
  double (*lag)(double t) = nullptr;
};

void WriteBag(const std::filesystem::path& path, const std::vector<Event>& events,
              const Topics& topics, const Recorder& recorder = {}) {
  rosbag::Bag bag(path.string(), rosbag::bagmode::Write);
  sensor_msgs::CameraInfo info = FakeDvrk::PlaneCameraInfo();
  sensor_msgs::PointCloud2 cloud = FakeDvrk::PlaneCloud(kPlaneZ);
  std::uint32_t seq = 0;
  for (const Event& e : events) {
    const bool arm = e.kind == Event::kMtm || e.kind == Event::kPsm || e.kind == Event::kGripper ||
                     e.kind == Event::kCoag;
    // The header's stamp (the sender's clock) and the bag's time (the recorder's receipt).
    const ros::Time stamp(kBegin + e.t - (arm ? recorder.clock_behind_s : 0.0));
    const ros::Time received(kBegin + e.t + (arm && recorder.lag ? recorder.lag(e.t) : 0.0));
    switch (e.kind) {
      case Event::kCameraInfo:
        info.header.stamp = stamp;
        bag.write(topics.camera_info, received, info);
        break;
      case Event::kCloud:
        cloud.header.stamp = stamp;
        bag.write(topics.cloud, received, cloud);
        break;
      case Event::kMtm:
      case Event::kPsm: {
        geometry_msgs::PoseStamped pose;
        pose.header.seq = seq++;
        pose.header.stamp = stamp;
        pose.pose.position.x = e.p.x();
        pose.pose.position.y = e.p.y();
        pose.pose.position.z = e.p.z();
        pose.pose.orientation.w = 1;
        bag.write(e.kind == Event::kMtm ? topics.mtm_pose : topics.psm_pose, received, pose);
        break;
      }
      case Event::kGripper: {
        sensor_msgs::JointState js;
        js.header.stamp = stamp;
        js.name = {"gripper"};
        js.position = {e.p.x()};
        bag.write(topics.gripper, received, js);
        break;
      }
      case Event::kCoag: {
        sensor_msgs::Joy joy;
        joy.header.stamp = stamp;
        joy.buttons = {static_cast<int>(e.p.x())};
        bag.write(topics.coag, received, joy);
        break;
      }
    }
  }
  bag.close();
}

// The same session without the node: the console and the controller called directly, the plane
// and the camera built from their definitions (not from the messages), the tool sample formed
// as the node's frames define it (X_CP and R_MC are the identity by default; the master's port is
// the motion scale times its position; an identity orientation puts the jaws along -z).
std::vector<ReplayRow> RunDirectly(const std::vector<Event>& events, const NodeConfig& config) {
  const int w = FakeDvrk::kWidth, h = FakeDvrk::kHeight;
  const double cx = (w - 1) / 2.0, cy = (h - 1) / 2.0, f = FakeDvrk::kF;
  std::vector<Eigen::Vector3f> points;
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const float z = static_cast<float>(kPlaneZ);
      points.emplace_back(static_cast<float>((u - cx) / f) * z,
                          static_cast<float>((v - cy) / f) * z, z);
    }
  const PointCloud plane = PointCloud::Organized(w, h, std::move(points));
  const CameraModel camera = CameraModel::Pinhole(w, h, f, f, cx, cy);

  ConsoleSession session(config.console);
  HapticController controller(config.haptics);
  ToolSample tool;
  bool have_camera = false;
  std::optional<Eigen::Vector3d> master;
  double master_t = -1;
  std::vector<ReplayRow> rows;
  const double period = 1.0 / config.haptics.rate_hz;
  int tick = 0;
  for (const Event& e : events) {
    const double now = 1.0 + e.t;  // the session's clock starts at 1 s
    for (; 1.0 + tick * period <= now + 1e-9; ++tick) {
      const double t = 1.0 + tick * period;
      const std::shared_ptr<const SafetyVolume> volume = session.volume();
      const HapticOutput out = controller.Step(t, tool, volume.get());
      session.SetToolFault(out.faulted() ? std::optional<std::string>("fault") : std::nullopt);
      rows.push_back({kBegin + tick * period, ConsoleStateName(session.state()),
                      config.R_MC * out.f_C, out.d_m, out.scale, out.faulted()});
    }
    switch (e.kind) {
      case Event::kCameraInfo:
        have_camera = true;
        break;
      case Event::kCloud:
        if (have_camera) {
          auto frame = std::make_shared<CloudFrame>();
          frame->cloud = plane;
          frame->camera = camera;
          frame->time_s = now;
          session.OnCloud(std::move(frame));
        }
        break;
      case Event::kCoag:
        session.OnPointerPedal(e.p.x() != 0, now);
        break;
      case Event::kGripper:
        session.OnGripper(e.p.x());
        break;
      case Event::kMtm:
        master = e.p;
        master_t = now;
        if (auto job = session.OnMaster(now, e.p)) {
          session.OnAreaOutcome(
              job->id, BuildSafetyArea(*job, config.console.build_threads, config.console.solid));
        }
        break;
      case Event::kPsm: {
        const Eigen::Vector3d p_C = config.X_CP * e.p;
        tool = ToolSample{};
        tool.stamp_s = now;
        tool.p_CT = p_C;
        tool.has_axis = true;
        tool.axis_C = Eigen::Vector3d(config.X_CP.linear() * Eigen::Vector3d(0, 0, -1));
        if (master && now - master_t <= config.master_max_age_s) {
          tool.has_master = true;
          tool.p_CM = Eigen::Vector3d(config.motion_scale * (config.R_MC.transpose() * *master));
        }
        break;
      }
    }
  }
  return rows;
}

TEST(ReplayTest, AScriptedBagReplaysExactlyAsTheControllerRunDirectlyOnItsSamples) {
  const NodeConfig config = DefaultNodeConfig();
  ASSERT_EQ(config.motion_scale, kScale);
  char dir_template[] = "/tmp/keepout-replay-XXXXXX";
  ASSERT_NE(mkdtemp(dir_template), nullptr);
  const std::filesystem::path dir = dir_template;
  const std::vector<Event> events = Script();
  WriteBag(dir / "scripted.bag", events, config.topics);

  const std::string command = KeepoutBinary() + " replay --bag " + (dir / "scripted.bag").string() +
                              " --out " + (dir / "replay.csv").string() + " 2> " +
                              (dir / "replay.log").string();
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  const std::vector<ReplayRow> replayed = ReadReplayCsv(dir / "replay.csv");
  const std::vector<ReplayRow> direct = RunDirectly(events, config);

  // Tick for tick: the same times, states, forces (the master's frame), clearances, blend and
  // fault flags.
  ASSERT_EQ(replayed.size(), direct.size());
  ASSERT_EQ(direct.size(), 3800u);  // 0 ms to 3799 ms
  std::size_t force_mismatches = 0;
  for (std::size_t k = 0; k < direct.size(); ++k) {
    const ReplayRow &r = replayed[k], &d = direct[k];
    ASSERT_NEAR(r.t, d.t, 1e-6) << "tick " << k;
    EXPECT_EQ(r.state, d.state) << "tick " << k;
    EXPECT_EQ(r.fault, d.fault) << "tick " << k;
    EXPECT_NEAR(r.scale, d.scale, 2e-6) << "tick " << k;
    if (std::isfinite(d.d))
      EXPECT_NEAR(r.d, d.d, 2e-6) << "tick " << k;
    else
      EXPECT_EQ(r.d, d.d) << "tick " << k;
    force_mismatches += (r.f - d.f).cwiseAbs().maxCoeff() > 2e-6;
  }
  EXPECT_EQ(force_mismatches, 0u);

  // And the session did what the script says, against eq. 3.2's closed form.
  const auto row_at = [&](double t) { return direct.at(static_cast<std::size_t>(t * 1000)); };
  EXPECT_EQ(row_at(0.05).state, "idle");
  EXPECT_EQ(row_at(1.0).state, "drawing");
  EXPECT_EQ(row_at(1.65).state, "armed");
  for (double t = 0; t < 1.7; t += 0.001) EXPECT_EQ(row_at(t).f.norm(), 0.0) << t;
  // Resting 2 mm deep: kp x 2 mm = 2 N along the plane's normal (towards the camera).
  for (double t = 2.2; t < 2.4; t += 0.001) {
    EXPECT_NEAR(row_at(t).f.z(), -2.0, 0.04) << t;
    EXPECT_NEAR(row_at(t).f.head<2>().norm(), 0.0, 0.02) << t;
  }
  // 5 mm deep: the 4 N cap.
  for (double t = 2.7; t < 2.8; t += 0.001) EXPECT_NEAR(row_at(t).f.norm(), 4.0, 1e-6) << t;
  // The stalled stream: the watchdog stops the force within its 25 ms (plus a tick)...
  EXPECT_FALSE(row_at(2.8).fault);
  for (double t = 2.8 + config.haptics.watchdog.max_age_s + 0.002; t < 2.86; t += 0.001) {
    EXPECT_TRUE(row_at(t).fault) << t;
    EXPECT_EQ(row_at(t).state, "fault") << t;
  }
  EXPECT_EQ(row_at(2.85).f.norm(), 0.0);
  // ... and ramps it back once poses return; the non-finite one faults again.
  EXPECT_NEAR(row_at(3.09).f.norm(), 4.0, 1e-6);
  EXPECT_TRUE(row_at(3.101).fault);
  EXPECT_EQ(row_at(3.101).f.norm(), 0.0);
  // Out in front of the plane again: no force.
  for (double t = 3.6; t < 3.8; t += 0.001) EXPECT_EQ(row_at(t).f.norm(), 0.0) << t;
  std::filesystem::remove_all(dir);
}

// A config with both arms replays its first pair, tick for tick as the one-pair config does,
// and says that the second was not replayed.
TEST(ReplayTest, ABothArmsConfigReplaysItsFirstPairAndSaysSo) {
  const NodeConfig config = DefaultNodeConfig();
  char dir_template[] = "/tmp/keepout-replay-XXXXXX";
  ASSERT_NE(mkdtemp(dir_template), nullptr);
  const std::filesystem::path dir = dir_template;
  const std::vector<Event> events = Script();
  WriteBag(dir / "scripted.bag", events, config.topics);
  std::ofstream(dir / "both.yaml")
      << "arms: [{mtm: MTMR, psm: PSM1}, {mtm: MTML, psm: PSM2}]\nframes: {identity: true}\n";
  const std::string command = KeepoutBinary() + " replay --bag " + (dir / "scripted.bag").string() +
                              " --config " + (dir / "both.yaml").string() + " --out " +
                              (dir / "replay.csv").string() + " 2> " +
                              (dir / "replay.log").string();
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  std::ifstream log(dir / "replay.log");
  const std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("1 more master-tool pair (arms); this replay is of the first, MTMR + PSM1"),
            std::string::npos)
      << text;
  const std::vector<ReplayRow> replayed = ReadReplayCsv(dir / "replay.csv");
  const std::vector<ReplayRow> direct = RunDirectly(events, config);
  ASSERT_EQ(replayed.size(), direct.size());
  std::size_t mismatches = 0;
  for (std::size_t k = 0; k < direct.size(); ++k)
    mismatches += (replayed[k].f - direct[k].f).cwiseAbs().maxCoeff() > 2e-6 ||
                  replayed[k].state != direct[k].state;
  EXPECT_EQ(mismatches, 0u);
  std::filesystem::remove_all(dir);
}

// The recorder falls behind while the tool pushes in (up to 120 ms from 1.7 s to 2.7 s, then
// catches up), and the dVRK's clock runs 2.5 s behind the recorder's: replayed on the stamps,
// the forces are those of the on-time bag, tick for tick, and the lag is reported. The
// sensitivity check: the same session with the arm's messages at their receipt times (as a
// replay on bag time would see them) gives different forces.
double RecorderLag(double t) {
  if (t < 1.7 || t > 2.7) return 0.0;
  return 0.12 * std::sin(M_PI * (t - 1.7));  // 0 at 1.7 s, 120 ms at 2.2 s, 0 at 2.7 s
}

TEST(ReplayTest, ARecorderThatFellBehindOnAnotherClockReplaysToTheSameForces) {
  const NodeConfig config = DefaultNodeConfig();
  char dir_template[] = "/tmp/keepout-replay-XXXXXX";
  ASSERT_NE(mkdtemp(dir_template), nullptr);
  const std::filesystem::path dir = dir_template;
  const std::vector<Event> events = Script();
  WriteBag(dir / "on_time.bag", events, config.topics);
  WriteBag(dir / "late.bag", events, config.topics, Recorder{2.5, RecorderLag});
  auto replay = [&](const std::string& name) {
    const std::string command =
        KeepoutBinary() + " replay --bag " + (dir / (name + ".bag")).string() + " --out " +
        (dir / (name + ".csv")).string() + " 2> " + (dir / (name + ".log")).string();
    EXPECT_EQ(std::system(command.c_str()), 0) << command;
    std::ifstream log(dir / (name + ".log"));
    std::stringstream text;
    text << log.rdbuf();
    return std::make_pair(ReadReplayCsv(dir / (name + ".csv")), text.str());
  };
  const auto [on_time, on_time_log] = replay("on_time");
  const auto [late, late_log] = replay("late");
  EXPECT_EQ(on_time_log.find("fell behind"), std::string::npos) << on_time_log;
  EXPECT_NE(late_log.find("the recorder fell behind"), std::string::npos) << late_log;
  EXPECT_NE(late_log.find("up to 120 ms"), std::string::npos) << late_log;
  ASSERT_EQ(late.size(), on_time.size());
  std::size_t mismatches = 0;
  for (std::size_t k = 0; k < on_time.size(); ++k) {
    ASSERT_NEAR(late[k].t, on_time[k].t, 1e-6) << "tick " << k;
    EXPECT_EQ(late[k].state, on_time[k].state) << "tick " << k;
    mismatches += (late[k].f - on_time[k].f).cwiseAbs().maxCoeff() > 2e-6;
  }
  EXPECT_EQ(mismatches, 0u);

  std::vector<Event> received = events;
  for (Event& e : received)
    if (e.kind != Event::kCloud && e.kind != Event::kCameraInfo) e.t += RecorderLag(e.t);
  std::stable_sort(received.begin(), received.end(),
                   [](const Event& a, const Event& b) { return a.t < b.t; });
  const std::vector<ReplayRow> at_receipt = RunDirectly(received, config);
  const std::vector<ReplayRow> at_stamps = RunDirectly(events, config);
  std::size_t differ = 0;
  for (std::size_t k = 0; k < std::min(at_receipt.size(), at_stamps.size()); ++k)
    differ += (at_receipt[k].f - at_stamps[k].f).norm() > 0.05;
  std::printf("replayed at receipt times, %zu of %zu ticks differ by more than 0.05 N\n", differ,
              at_stamps.size());
  EXPECT_GT(differ, 100u);
  std::filesystem::remove_all(dir);
}

// A session that follows the camera (frames.track_camera, the default with psm_in_camera) cannot
// be replayed from a bag without the camera's pose: the replay refuses it and says what to record,
// instead of computing forces for a tool it cannot place.
TEST(ReplayTest, ABagWithoutTheCameraPoseIsRefusedWhenTheConfigFollowsTheCamera) {
  const NodeConfig config = DefaultNodeConfig();
  char dir_template[] = "/tmp/keepout-replay-XXXXXX";
  ASSERT_NE(mkdtemp(dir_template), nullptr);
  const std::filesystem::path dir = dir_template;
  WriteBag(dir / "scripted.bag", Script(), config.topics);  // no /ECM/measured_cp in it
  std::ofstream(dir / "followed.yaml") << "frames: {psm_in_camera: true}\n";
  std::ofstream(dir / "fixed.yaml") << "frames: {psm_in_camera: true, track_camera: false}\n";
  const auto run = [&](const std::string& yaml) {
    const std::string command = KeepoutBinary() + " replay --bag " +
                                (dir / "scripted.bag").string() + " --config " +
                                (dir / yaml).string() + " --out " + (dir / "replay.csv").string() +
                                " 2> " + (dir / "replay.log").string();
    return std::system(command.c_str());
  };
  EXPECT_NE(run("followed.yaml"), 0);
  std::ifstream log(dir / "replay.log");
  const std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("no /ECM/measured_cp messages, but the config follows the camera"),
            std::string::npos)
      << text;
  EXPECT_FALSE(std::filesystem::exists(dir / "replay.csv"));  // no half-written output
  EXPECT_EQ(run("fixed.yaml"), 0);  // the same bag, the area in the camera frame: replays
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace keepout::ros_node::testing
