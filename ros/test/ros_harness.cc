#include "ros/test/ros_harness.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "ros/crtk_operating_state.h"
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/Wrench.h>
#include <geometry_msgs/WrenchStamped.h>
#include <netinet/in.h>
#include <opencv2/core.hpp>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/Joy.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/Bool.h>
#include <std_msgs/String.h>
#include <sys/socket.h>
#include <sys/wait.h>

#include "keepout/camera/stereo_rig.h"
#include "keepout/fixtures/synthetic_stereo.h"

namespace keepout::ros_node::testing {
namespace {

int FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    close(fd);
    throw std::runtime_error("cannot bind a loopback port");
  }
  socklen_t len = sizeof addr;
  getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  close(fd);
  return ntohs(addr.sin_port);
}

void Sleep(double s) { std::this_thread::sleep_for(std::chrono::duration<double>(s)); }

}  // namespace

std::string NodeBinary() { return KEEPOUT_NODE_BINARY; }
std::string GuardBinary() { return KEEPOUT_GUARD_BINARY; }
std::vector<ReplayRow> ReadReplayCsv(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  if (line != "t_s,state,fx_N,fy_N,fz_N,d_m,scale,fault")
    throw std::runtime_error(path.string() + ": not a keepout replay CSV (header '" + line + "')");
  std::vector<ReplayRow> rows;
  while (std::getline(in, line)) {
    std::stringstream s(line);
    std::string f[8];
    for (auto& field : f) std::getline(s, field, ',');
    rows.push_back({std::stod(f[0]),
                    f[1],
                    {std::stod(f[2]), std::stod(f[3]), std::stod(f[4])},
                    std::stod(f[5]),
                    std::stod(f[6]),
                    f[7] == "1"});
  }
  return rows;
}

ZeroDelay ZeroAfterLastGood(const std::vector<WrenchRecord>& wrenches) {
  std::size_t last_good = wrenches.size();
  for (std::size_t i = 0; i < wrenches.size(); ++i)
    if (wrenches[i].f.norm() > 0) last_good = i;
  ZeroDelay delay;
  if (last_good == wrenches.size()) return delay;
  for (std::size_t i = last_good + 1; i < wrenches.size(); ++i) {
    if (wrenches[i].f.norm() != 0) continue;
    delay.received_s = wrenches[i].t - wrenches[last_good].t;
    delay.stamped_s = wrenches[i].stamp - wrenches[last_good].stamp;
    break;
  }
  return delay;
}

std::string KeepoutBinary() { return KEEPOUT_BINARY; }
std::string ConfigDir() { return KEEPOUT_ROS_CONFIG_DIR; }
std::string RosPackageDir() { return KEEPOUT_ROS_PACKAGE_DIR; }

Child::Child(const std::vector<std::string>& argv, const std::filesystem::path& log) {
  // posix_spawn, not fork + exec: this process runs ROS threads that allocate, and a forked child
  // of a threaded process may only call async-signal-safe functions until it execs. Building the
  // argument list after fork once left a child (under AddressSanitizer) waiting forever on an
  // allocator lock that a thread of the parent held at the fork. Everything the child needs is
  // prepared here; the spawn itself only opens the log, joins a new process group and execs.
  std::vector<char*> args;
  args.reserve(argv.size() + 1);
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  posix_spawn_file_actions_t files;
  posix_spawnattr_t attr;
  posix_spawn_file_actions_init(&files);
  posix_spawn_file_actions_addopen(&files, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&files, 1, 2);
  posix_spawnattr_init(&attr);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP);
  posix_spawnattr_setpgroup(&attr, 0);
  const int err = posix_spawnp(&pid_, args[0], &files, &attr, args.data(), environ);
  posix_spawnattr_destroy(&attr);
  posix_spawn_file_actions_destroy(&files);
  if (err != 0) {
    pid_ = -1;
    throw std::runtime_error("cannot start " + argv[0] + ": " + std::strerror(err));
  }
}

bool Child::Running() {
  if (pid_ < 0 || status_ != -1) return false;
  int status = 0;
  if (waitpid(pid_, &status, WNOHANG) == pid_) {
    status_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    return false;
  }
  return true;
}

int Child::Stop(int signal, double timeout_s) {
  if (!Running()) return status_;
  kill(pid_, signal);
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    if (!Running()) return status_;
    Sleep(0.005);
  }
  return -1;
}

Child::~Child() {
  if (pid_ > 0 && Stop(SIGINT, 5) == -1) {
    kill(-pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
  }
}

RosWorld& RosWorld::Get() {
  static RosWorld world;
  return world;
}

RosWorld::RosWorld() {
  char pattern[] = "/tmp/keepout-ros-XXXXXX";
  dir_ = mkdtemp(pattern);
  const int port = FreePort();
  // KEEPOUT_TEST_ROS_IP: this process's address on a network the other hosts reach (the
  // two-host test runs in a network namespace); loopback otherwise.
  const char* ip_env = std::getenv("KEEPOUT_TEST_ROS_IP");
  const std::string ip = ip_env ? ip_env : "127.0.0.1";
  master_uri_ = "http://" + ip + ":" + std::to_string(port);
  setenv("ROS_MASTER_URI", master_uri_.c_str(), 1);
  setenv("ROS_IP", ip.c_str(), 1);
  setenv("ROS_HOME", dir_.c_str(), 1);
  setenv("ROS_LOG_DIR", (dir_ / "log").c_str(), 1);
  setenv("ROSCONSOLE_STDOUT_LINE_BUFFERED", "1", 1);
  master_ = std::make_unique<Child>(
      std::vector<std::string>{"/usr/bin/python3", "/usr/bin/rosmaster", "--core", "-p",
                               std::to_string(port), "-w", "3"},
      dir_ / "rosmaster.log");
  int argc = 1;
  char name[] = "keepout_test";
  char* argv[] = {name, nullptr};
  ros::init(argc, argv, "fake_dvrk",
            ros::init_options::NoSigintHandler | ros::init_options::AnonymousName |
                ros::init_options::NoRosout);
  for (int i = 0; i < 200 && !ros::master::check(); ++i) Sleep(0.05);
  if (!ros::master::check())
    throw std::runtime_error("rosmaster did not come up on " + master_uri_);
  ros::start();
}

RosWorld::~RosWorld() {
  ros::shutdown();
  master_.reset();
  std::error_code ignored;
  if (!std::getenv("KEEPOUT_KEEP_ROS_LOGS")) std::filesystem::remove_all(dir_, ignored);
}

FakeDvrk::FakeDvrk(const Options& options) : options_(options) {
  const bool v1 = options_.dvrk1;
  const std::string pedals = v1                ? "/dvrk/footpedals/"
                             : options_.dvrk24 ? "/console/"
                                               : "/footpedals/";
  const ros::TransportHints hints = ros::TransportHints().tcpNoDelay();
  // The second pair's left hand, left of the eyepieces' centre (HRSV: +x to the left).
  pairs_[1].mtm = Eigen::Vector3d(0.2, 0.065, 0);
  for (int arm = 0; arm < pairs(); ++arm) {
    Pair& pair = pairs_[arm];
    const std::string mtm = arm == 0 ? "MTMR" : "MTML", psm = arm == 0 ? "PSM1" : "PSM2";
    const std::string m = v1 ? "/dvrk/" + mtm : "/" + mtm, p = v1 ? "/dvrk/" + psm : "/" + psm;
    pair.mtm_pub = nh_.advertise<geometry_msgs::PoseStamped>(
        v1 ? m + "/position_cartesian_current" : m + "/measured_cp", 10);
    pair.psm_pub = nh_.advertise<geometry_msgs::PoseStamped>(
        v1 ? p + "/position_cartesian_current" : p + "/measured_cp", 10);
    pair.gripper_pub = nh_.advertise<sensor_msgs::JointState>(
        v1 ? m + "/state_gripper_current" : m + "/gripper/measured_js", 10);
    if (v1) {
      pair.wrench_sub = nh_.subscribe<geometry_msgs::Wrench>(
          m + "/set_wrench_body", 2000,
          [this, arm](const geometry_msgs::WrenchConstPtr& w) {
            OnWrench({Now(), {w->force.x, w->force.y, w->force.z}}, false, arm);
          },
          ros::VoidConstPtr(), hints);
      continue;
    }
    pair.wrench_sub = nh_.subscribe<geometry_msgs::WrenchStamped>(
        m + "/body/servo_cf", 2000,
        [this, arm](const geometry_msgs::WrenchStampedConstPtr& w) {
          OnWrench({Now(),
                    {w->wrench.force.x, w->wrench.force.y, w->wrench.force.z},
                    w->header.stamp.toSec()},
                   false, arm);
        },
        ros::VoidConstPtr(), hints);
    // Through the teleoperation (dVRK 2.2 on): its own servo_cf, added to the MTM's command
    // only while the pair follows.
    const std::string teleop = "/" + mtm + "_" + psm;
    pair.teleop_wrench_sub = nh_.subscribe<geometry_msgs::WrenchStamped>(
        teleop + "/following/mtm/body/servo_cf", 2000,
        [this, arm](const geometry_msgs::WrenchStampedConstPtr& w) {
          OnWrench({Now(),
                    {w->wrench.force.x, w->wrench.force.y, w->wrench.force.z},
                    w->header.stamp.toSec()},
                   /*through_teleop=*/true, arm);
        },
        ros::VoidConstPtr(), hints);
    pair.following_pub = nh_.advertise<std_msgs::Bool>(teleop + "/following", 10);
    pair.operating_state_pub = nh_.advertise<CrtkOperatingState>(m + "/operating_state", 10);
  }
  ecm_pub_ = nh_.advertise<geometry_msgs::PoseStamped>(
      v1 ? "/dvrk/ECM/position_cartesian_current" : "/ECM/measured_cp", 10);
  clutch_pub_ = nh_.advertise<sensor_msgs::Joy>(pedals + "clutch", 10);
  coag_pub_ = nh_.advertise<sensor_msgs::Joy>(
      options_.dvrk24 ? options_.pointer_pedal : pedals + "coag", 10);
  // dVRK 2.4's console event (on a console without a head sensor it is the COAG pedal, held).
  if (options_.dvrk24)
    operator_present_pub_ = nh_.advertise<sensor_msgs::Joy>("/console/operator_present", 10);
  camera_pub_ = nh_.advertise<sensor_msgs::Joy>(pedals + "camera", 10);
  cloud_pub_ = nh_.advertise<sensor_msgs::PointCloud2>(options_.camera + "/points2", 2);
  info_pub_ = nh_.advertise<sensor_msgs::CameraInfo>(options_.camera + "/left/camera_info", 2);
  if (options_.stereo || options_.left_image)
    left_pub_ = nh_.advertise<sensor_msgs::Image>("/stereo/left/image_rect", 2);
  if (options_.stereo) {
    right_pub_ = nh_.advertise<sensor_msgs::Image>("/stereo/right/image_rect", 2);
    right_info_pub_ = nh_.advertise<sensor_msgs::CameraInfo>("/stereo/right/camera_info", 2);
  }
  if (!v1)
    gravity_sub_ = nh_.subscribe<std_msgs::Bool>("/MTMR/use_gravity_compensation", 10,
                                                 [this](const std_msgs::BoolConstPtr& b) {
                                                   const std::lock_guard<std::mutex> lock(mutex_);
                                                   gravity_compensation_ = b->data;
                                                 });
  const std::string console = v1 ? "/dvrk/console/teleop/" : "/console/teleop/";
  teleop_enabled_pub_ = nh_.advertise<std_msgs::Bool>(console + "enabled", 10);
  teleop_enable_sub_ = nh_.subscribe<std_msgs::Bool>(
      console + "enable", 10, [this](const std_msgs::BoolConstPtr& b) {
        bool changed;
        {
          const std::lock_guard<std::mutex> lock(mutex_);
          teleop_requests_.push_back(b->data);
          changed = b->data != teleop_enabled_;
          SwitchTeleop(b->data);
        }
        if (changed) {
          std_msgs::Bool enabled;
          enabled.data = b->data;
          teleop_enabled_pub_.publish(enabled);
          PublishFollowing(b->data);
        }
      });
  state_sub_ = nh_.subscribe<std_msgs::String>("/keepout/state", 100,
                                               [this](const std_msgs::StringConstPtr& s) {
                                                 const std::lock_guard<std::mutex> lock(mutex_);
                                                 states_.push_back(s->data);
                                               });
  spinner_ = std::make_unique<ros::AsyncSpinner>(2);
  spinner_->start();
  for (int arm = 0; arm < pairs(); ++arm) SetGripper(0.6, arm);
  pose_thread_ = std::thread([this] { PoseThread(); });
  cloud_thread_ = std::thread([this] { CloudThread(); });
}

FakeDvrk::~FakeDvrk() {
  running_ = false;
  pose_thread_.join();
  cloud_thread_.join();
  spinner_->stop();
}

void FakeDvrk::PoseThread() {
  const auto period = std::chrono::duration<double>(1.0 / options_.rate_hz);
  auto next = std::chrono::steady_clock::now();
  std::uint32_t seq = 0;
  Eigen::Vector3d last_psm = Eigen::Vector3d::Constant(NAN);
  while (running_) {
    next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
    std::this_thread::sleep_until(next);
    ++seq;
    for (int arm = 0; arm < pairs(); ++arm) {
      Pair& pair = pairs_[arm];
      if (!pair.poses_on) continue;
      Eigen::Vector3d mtm, psm;
      Eigen::Isometry3d ecm;
      {
        const std::lock_guard<std::mutex> lock(mutex_);
        mtm = pair.mtm;
        ecm = ecm_;
        psm = ecm.inverse() * PsmPosition(arm);  // in the camera frame, which the ECM carries
      }
      // The dVRK's camera axes E: OpenCV's optical frame C with x and y negated (a half turn F
      // about z). The ECM's base B is E at the start, so X_BE = F X_WC F.
      const Eigen::Matrix3d F = Eigen::Vector3d(-1, -1, 1).asDiagonal();
      geometry_msgs::PoseStamped pose;
      pose.header.seq = seq;
      const double sent = Now();
      pose.header.stamp.fromSec(sent);
      pose.pose.orientation.w = 1;
      pose.pose.position.x = mtm.x();
      pose.pose.position.y = mtm.y();
      pose.pose.position.z = mtm.z();
      pair.mtm_pub.publish(pose);
      // A dVRK with its SUJ reports the PSM in the ECM's tip frame E (its base frame is the ECM
      // tip's, updated as the ECM moves: mtsIntuitiveResearchKitSUJ), the tool's own axes (those
      // of W: the tool is not turned) seen from there.
      auto put = [&pose](const Eigen::Vector3d& p, const Eigen::Matrix3d& R) {
        const Eigen::Quaterniond q(R);
        pose.pose.position.x = p.x();
        pose.pose.position.y = p.y();
        pose.pose.position.z = p.z();
        pose.pose.orientation.w = q.w();
        pose.pose.orientation.x = q.x();
        pose.pose.orientation.y = q.y();
        pose.pose.orientation.z = q.z();
      };
      const Eigen::Matrix3d R_CW = ecm.linear().transpose();
      put(F * psm, F * R_CW);
      pair.psm_pub.publish(pose);
      if (arm == 0) {
        // The ECM's tip E in its base B.
        put(F * ecm.translation(), F * ecm.linear() * F);
        ecm_pub_.publish(pose);
        last_pose_sent_ = Now();
      }
      // The dVRK's bridge publishes the gripper's joint state periodically, as it does the
      // poses (at its ROS period, 10 ms here), not only when it changes.
      if (seq % 10 == 0) {
        const std::lock_guard<std::mutex> publishing(gripper_publish_);
        double rad;
        {
          const std::lock_guard<std::mutex> lock(mutex_);
          rad = pair.gripper;
        }
        PublishGripper(rad, arm);
      }
      if (arm == 0 && psm != last_psm) {
        const std::lock_guard<std::mutex> lock(mutex_);
        tool_changes_.push_back(sent);
        tool_path_.emplace_back(sent, psm);
      }
      if (arm == 0) last_psm = psm;
    }
  }
}

sensor_msgs::CameraInfo FakeDvrk::PlaneCameraInfo() {
  sensor_msgs::CameraInfo info;
  info.header.frame_id = "camera_left";
  info.width = kWidth;
  info.height = kHeight;
  info.distortion_model = "plumb_bob";
  info.D = {0, 0, 0, 0, 0};
  const double cx = (kWidth - 1) / 2.0, cy = (kHeight - 1) / 2.0;
  info.K = {kF, 0, cx, 0, kF, cy, 0, 0, 1};
  info.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  info.P = {kF, 0, cx, 0, 0, kF, cy, 0, 0, 0, 1, 0};
  return info;
}

sensor_msgs::PointCloud2 FakeDvrk::PlaneCloud(double plane_z) {
  return PlaneCloud(plane_z, Eigen::Isometry3d::Identity());
}

sensor_msgs::PointCloud2 FakeDvrk::PlaneCloud(double plane_z, const Eigen::Isometry3d& X_WC) {
  const double cx = (kWidth - 1) / 2.0, cy = (kHeight - 1) / 2.0;
  sensor_msgs::PointCloud2 cloud;
  cloud.header.frame_id = "camera_left";
  cloud.width = kWidth;
  cloud.height = kHeight;
  cloud.point_step = 16;  // x y z and a pad, as stereo_image_proc's xyz + rgb
  cloud.row_step = cloud.point_step * kWidth;
  for (const char* name : {"x", "y", "z"}) {
    sensor_msgs::PointField f;
    f.name = name;
    f.offset = static_cast<std::uint32_t>(4 * cloud.fields.size());
    f.datatype = sensor_msgs::PointField::FLOAT32;
    f.count = 1;
    cloud.fields.push_back(f);
  }
  cloud.data.resize(std::size_t{cloud.row_step} * kHeight);
  // The plane z_W = plane_z as the camera at X_WC sees it: each pixel's ray meets it.
  const Eigen::Isometry3d X_CW = X_WC.inverse();
  const Eigen::Vector3d n_C = X_CW.linear() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d q_C = X_CW * Eigen::Vector3d(0, 0, plane_z);
  for (int v = 0; v < kHeight; ++v)
    for (int u = 0; u < kWidth; ++u) {
      const Eigen::Vector3d ray((u - cx) / kF, (v - cy) / kF, 1);
      const double t = n_C.dot(q_C) / n_C.dot(ray);
      const Eigen::Vector3f p = (t * ray).cast<float>();
      const float xyz[3] = {p.x(), p.y(), p.z()};
      std::memcpy(&cloud.data[v * cloud.row_step + u * cloud.point_step], xyz, 12);
    }
  return cloud;
}

void FakeDvrk::CloudThread() {
  sensor_msgs::CameraInfo info = PlaneCameraInfo();
  sensor_msgs::PointCloud2 cloud = PlaneCloud(options_.plane_z);
  const double cx = (kWidth - 1) / 2.0, cy = (kHeight - 1) / 2.0;
  // The stereo pair of the same plane, textured (keepout/sim's renderer, a rectified rig).
  constexpr double kBaseline = 0.02;
  sensor_msgs::CameraInfo right_info = info;
  right_info.P[3] = -kF * kBaseline;
  std::array<sensor_msgs::Image, 2> images;
  const bool imaging = options_.stereo || options_.left_image;
  auto render = [&](const Eigen::Vector2d& offset) {
    StereoScene scene;
    scene.base_depth_m = options_.plane_z;
    scene.wave_amplitude_m = 0;
    scene.texture_cell_m = 0.0015;
    scene.texture_offset_x_m = offset.x();
    scene.texture_offset_y_m = offset.y();
    const auto pair = RenderStereoPair(
        StereoRig::Rectified(CameraModel::Pinhole(kWidth, kHeight, kF, kF, cx, cy), kBaseline),
        scene);
    for (int k = 0; k < 2; ++k) {
      const cv::Mat& grey = k == 0 ? pair.first : pair.second;
      images[k].header.frame_id = "camera_left";
      images[k].width = kWidth;
      images[k].height = kHeight;
      images[k].encoding = "mono8";
      images[k].step = kWidth;
      images[k].data.assign(grey.data, grey.data + grey.total());
    }
  };
  Eigen::Vector2d rendered_offset(0, 0);
  if (imaging) render(rendered_offset);
  Eigen::Isometry3d seen_from = Eigen::Isometry3d::Identity();
  while (running_) {
    Eigen::Vector2d offset;
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      // A camera moved across the plane (not turned, nor along its axis) sees the texture move
      // the other way: its image is the texture's, offset by the slide less the camera's move.
      offset = tissue_offset_ - ecm_.translation().head<2>();
    }
    if (imaging && offset != rendered_offset) {  // the tissue slid: its texture moved
      rendered_offset = offset;
      render(offset);
    }
    const Eigen::Isometry3d camera = Ecm();
    if (!camera.isApprox(seen_from, 1e-12)) {  // the camera moved: the plane as it sees it now
      seen_from = camera;
      cloud = PlaneCloud(options_.plane_z, camera);
    }
    const ros::Time now = ros::Time::now();
    info.header.stamp = cloud.header.stamp = right_info.header.stamp = now;
    info_pub_.publish(info);
    if (options_.stereo) {
      right_info_pub_.publish(right_info);
      images[0].header.stamp = images[1].header.stamp = now;
      left_pub_.publish(images[0]);
      right_pub_.publish(images[1]);
    } else if (bad_clouds_) {
      // A cloud whose data is shorter than row_step x height, as a broken driver might send.
      sensor_msgs::PointCloud2 bad = cloud;
      bad.data.resize(bad.data.size() / 2);
      cloud_pub_.publish(bad);
    } else {
      if (options_.left_image) {  // first: the node pairs each cloud with the latest image
        images[0].header.stamp = now;
        left_pub_.publish(images[0]);
      }
      cloud_pub_.publish(cloud);
    }
    Sleep(0.1);
  }
}

bool FakeDvrk::WaitForNode(double timeout_s, bool wrench) {
  const double end = Now() + timeout_s;
  while (Now() < end) {
    const ros::Publisher& camera = options_.stereo ? right_pub_ : cloud_pub_;
    if (pairs_[pairs() - 1].psm_pub.getNumSubscribers() > 0 && camera.getNumSubscribers() > 0 &&
        ecm_pub_.getNumSubscribers() > 0 && coag_pub_.getNumSubscribers() > 0 &&
        pairs_[pairs() - 1].gripper_pub.getNumSubscribers() > 0 &&
        (!wrench || pairs_[pairs() - 1].wrench_sub.getNumPublishers() > 0 ||
         pairs_[pairs() - 1].teleop_wrench_sub.getNumPublishers() > 0)) {
      Sleep(0.3);  // let the cloud and the camera_info arrive
      return true;
    }
    Sleep(0.02);
  }
  return false;
}

bool FakeDvrk::WaitForTaskNode(double timeout_s) {
  const double end = Now() + timeout_s;
  while (Now() < end) {
    if (pairs_[0].mtm_pub.getNumSubscribers() > 0 && coag_pub_.getNumSubscribers() > 0 &&
        clutch_pub_.getNumSubscribers() > 0 && pairs_[0].gripper_pub.getNumSubscribers() > 0 &&
        pairs_[0].wrench_sub.getNumPublishers() > 0)
      return true;
    Sleep(0.02);
  }
  return false;
}

void FakeDvrk::DrawOutline(const std::vector<Eigen::Vector2d>& outline_px, int width, int height,
                           double segment_s) {
  for (int attempt = 0; attempt < 30 && LastState().rfind("drawing", 0) != 0; ++attempt) {
    TapPedal("coag");
    const double until = Now() + 2;
    while (Now() < until && LastState().rfind("drawing", 0) != 0) Sleep(0.005);
  }
  auto at = [&](const Eigen::Vector2d& px) { return MtmForPixel(px.x(), px.y(), width, height); };
  MoveMtm(at(outline_px.front()), 0.2);
  SetGripper(0.1);
  for (std::size_t i = 1; i <= outline_px.size(); ++i)
    MoveMtm(at(outline_px[i % outline_px.size()]), segment_s);
  SetGripper(0.6);
}

bool FakeDvrk::WaitForSubscribers(int count, double timeout_s) {
  const double end = Now() + timeout_s;
  while (Now() < end) {
    if (static_cast<int>(pairs_[0].psm_pub.getNumSubscribers()) >= count &&
        static_cast<int>(coag_pub_.getNumSubscribers()) >= count &&
        static_cast<int>(cloud_pub_.getNumSubscribers()) >= count)
      return true;
    Sleep(0.02);
  }
  return false;
}

void FakeDvrk::TapPedal(const std::string& pedal) {
  const ros::Publisher& pub = pedal == "coag"     ? coag_pub_
                              : pedal == "camera" ? camera_pub_
                                                  : clutch_pub_;
  sensor_msgs::Joy joy;
  joy.buttons = {1};
  pub.publish(joy);
  Sleep(0.05);
  joy.buttons = {0};
  pub.publish(joy);
  Sleep(0.05);
}

void FakeDvrk::SetGripper(double rad, int arm) {
  Pair& pair = pairs_[arm];
  {
    const std::lock_guard<std::mutex> publishing(gripper_publish_);
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      if (teleop_enabled_ && rad < 0.25 && pair.gripper >= 0.25) ++pair.jaw_closings;
      pair.gripper = rad;
    }
    PublishGripper(rad, arm);
  }
  Sleep(0.03);
}

void FakeDvrk::PublishGripper(double rad, int arm) {
  sensor_msgs::JointState js;
  js.header.stamp = ros::Time::now();
  js.name = {"gripper"};
  js.position = {rad};
  pairs_[arm].gripper_pub.publish(js);
}

void FakeDvrk::MoveMtm(const Eigen::Vector3d& p, double duration_s, int arm) {
  Eigen::Vector3d start;
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    start = pairs_[arm].mtm;
  }
  const int steps = std::max(1, static_cast<int>(duration_s * 1000));
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 1; i <= steps; ++i) {
    std::this_thread::sleep_until(t0 + std::chrono::microseconds(1000 * i));
    const std::lock_guard<std::mutex> lock(mutex_);
    pairs_[arm].mtm = start + (p - start) * (static_cast<double>(i) / steps);
  }
}

Eigen::Vector3d FakeDvrk::MtmForPixel(double u, double v, int width, int height) {
  // The right MTM's thesis workspace (x 0.04..0.36 m, y -0.03..0.16 m, its x to the operator's
  // right) in HRSV, whose x points to the operator's left: the image's left border is the hand
  // furthest left, x = -0.04 m; its right border x = -0.36 m.
  const double x_left = -0.04, x_right = -0.36, y_bottom = -0.03, y_top = 0.16;
  const double fu = u / (width - 1), fv = v / (height - 1);
  return {x_left + fu * (x_right - x_left), y_top + fv * (y_bottom - y_top), 0};
}

Eigen::Vector3d FakeDvrk::HandToCamera(const Eigen::Vector3d& v_M) {
  // HRSV (x left, y up, z away from the operator) to the camera's optical frame (x right, y down,
  // z into the scene), for an upright image in the eyepieces: the hand moving right moves the
  // tool right on the screen.
  return {-v_M.x(), -v_M.y(), v_M.z()};
}

void FakeDvrk::MoveEcm(const Eigen::Vector3d& delta_C, const Eigen::AngleAxisd& turn,
                       double duration_s) {
  Eigen::Isometry3d from;
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    from = ecm_;
  }
  const int steps = duration_s > 0 ? std::max(1, static_cast<int>(duration_s * 100)) : 1;
  for (int i = 1; i <= steps; ++i) {
    if (i > 1) Sleep(duration_s / steps);
    const double s = static_cast<double>(i) / steps;
    Eigen::Isometry3d to = from;
    to.translate(s * delta_C);
    to.rotate(Eigen::AngleAxisd(s * turn.angle(), turn.axis()));
    const std::lock_guard<std::mutex> lock(mutex_);
    // The PSM stays where it is in the patient while the camera moves (the console hands the
    // MTM to the ECM), and the teleoperation re-aligns to the new view afterwards.
    Eigen::Vector3d tools[2];
    for (int arm = 0; arm < pairs(); ++arm) tools[arm] = PsmPosition(arm);
    ecm_ = to;
    for (int arm = 0; arm < pairs(); ++arm)
      pairs_[arm].psm_offset =
          tools[arm] - ecm_.linear() * (options_.scale * HandToCamera(pairs_[arm].mtm));
  }
}

void FakeDvrk::SlideTissue(const Eigen::Vector2d& delta_W, double duration_s) {
  Eigen::Vector2d from;
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    from = tissue_offset_;
  }
  const int steps = std::max(1, static_cast<int>(std::lround(duration_s * 10)));
  for (int i = 1; i <= steps; ++i) {
    Sleep(duration_s / steps);
    const std::lock_guard<std::mutex> lock(mutex_);
    tissue_offset_ = from + delta_W * (static_cast<double>(i) / steps);
  }
}

Eigen::Isometry3d FakeDvrk::Ecm() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return ecm_;
}

void FakeDvrk::PlaceTool(const Eigen::Vector3d& p_W, int arm) {
  const std::lock_guard<std::mutex> lock(mutex_);
  Pair& pair = pairs_[arm];
  pair.psm_offset = p_W - ecm_.linear() * (options_.scale * HandToCamera(pair.mtm));
  pair.psm_held = p_W;
}

Eigen::Vector3d FakeDvrk::PsmPosition(int arm) const {
  // The teleoperation moves the tool along the hand's motion as the camera shows it.
  const Pair& pair = pairs_[arm];
  return teleop_enabled_
             ? Eigen::Vector3d(pair.psm_offset +
                               ecm_.linear() * (options_.scale * HandToCamera(pair.mtm)))
             : pair.psm_held;
}

void FakeDvrk::SwitchTeleop(bool enabled) {
  if (enabled == teleop_enabled_) return;
  // /console/teleop/enable switches every pair's teleoperation.
  for (int arm = 0; arm < pairs(); ++arm) {
    Pair& pair = pairs_[arm];
    if (enabled) {  // re-aligned where it stands
      pair.psm_offset = pair.psm_held - ecm_.linear() * (options_.scale * HandToCamera(pair.mtm));
    } else {
      pair.psm_held = PsmPosition(arm);
      if (pair.applied_through_teleop) pair.applied.setZero();  // no longer added
    }
  }
  teleop_enabled_ = enabled;
}

void FakeDvrk::PublishFollowing(bool following) {
  std_msgs::Bool msg;
  msg.data = following;
  for (int arm = 0; arm < pairs(); ++arm) pairs_[arm].following_pub.publish(msg);
}

double FakeDvrk::ToolExcursion(const Eigen::Vector3d& from, double since_t) {
  const std::lock_guard<std::mutex> lock(mutex_);
  double most = 0;
  for (const auto& [t, p] : tool_path_)
    if (t >= since_t) most = std::max(most, (p - from).norm());
  return most;
}

void FakeDvrk::SetTeleopEnabled(bool enabled) {
  for (int i = 0; i < 200 && teleop_enabled_pub_.getNumSubscribers() == 0; ++i) Sleep(0.05);
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    SwitchTeleop(enabled);
  }
  std_msgs::Bool msg;
  msg.data = enabled;
  teleop_enabled_pub_.publish(msg);
  PublishFollowing(enabled);
}

bool FakeDvrk::TeleopEnabled() {
  const std::lock_guard<std::mutex> lock(mutex_);
  return teleop_enabled_;
}

std::vector<bool> FakeDvrk::TeleopRequests() {
  const std::lock_guard<std::mutex> lock(mutex_);
  return teleop_requests_;
}

int FakeDvrk::JawClosings(int arm) {
  const std::lock_guard<std::mutex> lock(mutex_);
  return pairs_[arm].jaw_closings;
}

Eigen::Vector3d FakeDvrk::Mtm(int arm) const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return pairs_[arm].mtm;
}

Eigen::Vector3d FakeDvrk::Tool(int arm) const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return PsmPosition(arm);
}

void FakeDvrk::DrawRectangle(double u0, double v0, double u1, double v1, int arm) {
  const Eigen::Vector3d tool = Tool(arm);
  // Pointer mode; the node refuses it until its first cloud (or stereo pair) has arrived.
  // Each tap gets an answer on /keepout/state (drawing, or why not) before the next one.
  for (int attempt = 0; attempt < 30; ++attempt) {
    std::size_t answered;
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      answered = states_.size();
    }
    TapPedal("coag");
    const double end = Now() + 10;
    while (Now() < end) {
      {
        const std::lock_guard<std::mutex> lock(mutex_);
        if (states_.size() > answered) break;
      }
      Sleep(0.005);
    }
    if (LastState().rfind("drawing", 0) == 0) break;
    Sleep(0.3);
  }
  // The first pair's master is the pointer. Another master takes it with a squeeze of its
  // gripper, where the pointer is (at the first master's place), and then moves it by its own
  // displacements: its hand for pixel (u, v) is MtmForPixel(u, v) shifted by where it is.
  Eigen::Vector3d shift = Eigen::Vector3d::Zero();
  if (arm != 0) {
    Sleep(0.05);
    SetGripper(0.1, arm);
    SetGripper(0.6, arm);
    Sleep(0.05);
    shift = Mtm(arm) - Mtm(0);
  }
  auto at = [&](double u, double v) { return Eigen::Vector3d(MtmForPixel(u, v) + shift); };
  MoveMtm(at(u0, v0), 0.2, arm);
  SetGripper(0.1, arm);
  MoveMtm(at(u1, v0), 0.3, arm);
  MoveMtm(at(u1, v1), 0.3, arm);
  MoveMtm(at(u0, v1), 0.3, arm);
  MoveMtm(at(u0, v0), 0.3, arm);
  SetGripper(0.6, arm);
  PlaceTool(tool, arm);  // the surgeon's hand repositions: the tool is back where it was
}

bool FakeDvrk::WaitForState(const std::string& prefix, double timeout_s) {
  const double end = Now() + timeout_s;
  while (Now() < end) {
    if (LastState().rfind(prefix, 0) == 0) return true;
    Sleep(0.005);
  }
  return false;
}

bool FakeDvrk::WaitForStateText(const std::string& part, double timeout_s) {
  const double end = Now() + timeout_s;
  while (Now() < end) {
    if (LastState().find(part) != std::string::npos) return true;
    Sleep(0.005);
  }
  return false;
}

std::string FakeDvrk::LastState() {
  const std::lock_guard<std::mutex> lock(mutex_);
  return states_.empty() ? "" : states_.back();
}

std::vector<double> FakeDvrk::ToolChanges() {
  const std::lock_guard<std::mutex> lock(mutex_);
  return tool_changes_;
}

std::vector<WrenchRecord> FakeDvrk::Wrenches(double since_t, int arm) {
  const std::lock_guard<std::mutex> lock(mutex_);
  std::vector<WrenchRecord> out;
  for (const auto& w : pairs_[arm].wrenches)
    if (w.t >= since_t) out.push_back(w);
  return out;
}

std::vector<WrenchRecord> FakeDvrk::WrenchesSentSince(double since_t, double timeout_s, int arm) {
  const double asked = Now();
  const Pair& pair = pairs_[arm];
  for (const double until = asked + timeout_s; Now() < until;) {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      if (!pair.wrenches.empty() && pair.wrenches.back().sent() >= asked) break;
    }
    Sleep(0.005);
  }
  const std::lock_guard<std::mutex> lock(mutex_);
  std::vector<WrenchRecord> out;
  for (const auto& w : pair.wrenches)
    if (w.sent() >= since_t) out.push_back(w);
  return out;
}

Eigen::Vector3d FakeDvrk::AppliedForce(int arm) {
  const std::lock_guard<std::mutex> lock(mutex_);
  return pairs_[arm].applied;
}

void FakeDvrk::OnWrench(const WrenchRecord& record, bool through_teleop, int arm) {
  const std::lock_guard<std::mutex> lock(mutex_);
  Pair& pair = pairs_[arm];
  pair.wrenches.push_back(record);
  if (pair.mtm_state == "ENABLED" && pair.mtm_homed && (!through_teleop || teleop_enabled_)) {
    pair.applied = record.f;  // effort mode, this wrench, until the next one
    pair.applied_through_teleop = through_teleop;
  } else {
    ++pair.refused;
  }
}

void FakeDvrk::SetMtmState(const std::string& state, bool homed, int arm) {
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    Pair& pair = pairs_[arm];
    pair.mtm_state = state;
    pair.mtm_homed = homed;
    if (state != "ENABLED") pair.applied.setZero();  // a disabled arm applies no effort
  }
  CrtkOperatingState msg;
  msg.header.stamp = ros::Time::now();
  msg.state = state;
  msg.is_homed = homed;
  pairs_[arm].operating_state_pub.publish(msg);
}

std::size_t FakeDvrk::RefusedWrenches(int arm) {
  const std::lock_guard<std::mutex> lock(mutex_);
  return pairs_[arm].refused;
}

bool FakeDvrk::GravityCompensation() {
  const std::lock_guard<std::mutex> lock(mutex_);
  return gravity_compensation_;
}

}  // namespace keepout::ros_node::testing
