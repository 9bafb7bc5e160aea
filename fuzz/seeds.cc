// The harness table and the seeds our own writers make for each target.

#include <cmath>
#include <cstring>
#include <limits>

#include "fuzz/harness.h"
#include <Eigen/Geometry>

#include "keepout/camera/camera_yaml.h"
#include "keepout/camera/stereo_rig.h"
#include "keepout/cloud/cloud_io.h"
#include "keepout/cloud/mesh_io.h"
#include "keepout/selection/lasso_json.h"
#include "keepout/study/trial_table.h"

namespace keepout::fuzz {
namespace {

PointCloud SmallOrganisedCloud() {
  std::vector<Eigen::Vector3f> points;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) {
      const float u = 0.001f * static_cast<float>(c), v = 0.001f * static_cast<float>(r);
      points.push_back(r == 1 && c == 2 ? Eigen::Vector3f(nan, nan, nan)
                                        : Eigen::Vector3f(u, v, 0.05f + u));
    }
  }
  return PointCloud::Organized(4, 3, std::move(points));
}

PointCloud SmallColouredCloud() {
  PointCloud cloud = PointCloud::Unorganized(
      {{0, 0, 0.05f}, {0.01f, 0, 0.06f}, {0, 0.01f, 0.07f}, {-0.02f, 0.003f, 0.08f}});
  cloud.normals.assign(cloud.size(), Eigen::Vector3f(0, 0, -1));
  cloud.colors = {{255, 0, 0}, {0, 255, 0}, {0, 0, 255}, {12, 34, 56}};
  return cloud;
}

TriangleMesh Tetrahedron() {
  TriangleMesh mesh;
  mesh.vertices = {{0, 0, 0}, {0.01f, 0, 0}, {0, 0.01f, 0}, {0, 0, 0.01f}};
  mesh.triangles = {{{0, 2, 1}}, {{0, 1, 3}}, {{0, 3, 2}}, {{1, 2, 3}}};
  return mesh;
}

CameraModel Camera() {
  CameraModel camera = CameraModel::Pinhole(640, 480, 800.5, 801.25, 320.5, 240.25);
  camera.distortion_model = DistortionModel::kPlumbBob;
  camera.distortion = {-0.1, 0.01, 0.001, -0.002, 0.0};
  return camera;
}

template <typename T>
void Put(std::string* out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  out->append(bytes, sizeof(T));
}

// The byte layout of fuzz/ros_harness.cc's Reader.
std::string RosCloudSeed() {
  std::string s;
  Put<std::uint8_t>(&s, 0);
  Put<std::uint32_t>(&s, 2);   // height
  Put<std::uint32_t>(&s, 3);   // width
  Put<std::uint32_t>(&s, 16);  // point_step
  Put<std::uint32_t>(&s, 48);  // row_step
  Put<std::uint8_t>(&s, 0);    // little-endian
  Put<std::uint8_t>(&s, 3);    // x, y, z
  for (std::uint8_t k = 0; k < 3; ++k) {
    Put<std::uint8_t>(&s, k);
    Put<std::uint32_t>(&s, 4u * k);
    Put<std::uint8_t>(&s, 7);  // FLOAT32
    Put<std::uint32_t>(&s, 1);
  }
  for (int i = 0; i < 6; ++i) {
    Put<float>(&s, 0.001f * static_cast<float>(i));
    Put<float>(&s, 0.002f);
    Put<float>(&s, 0.05f);
    Put<float>(&s, 0);
  }
  return s;
}

std::string RosImageSeed(std::uint8_t encoding, int channels) {
  std::string s;
  Put<std::uint8_t>(&s, 1);
  Put<std::uint32_t>(&s, 3);  // height
  Put<std::uint32_t>(&s, 4);  // width
  Put<std::uint32_t>(&s, static_cast<std::uint32_t>(4 * channels));
  Put<std::uint8_t>(&s, encoding);
  Put<std::uint8_t>(&s, 0);
  for (int i = 0; i < 12 * channels; ++i) Put<std::uint8_t>(&s, static_cast<std::uint8_t>(i * 7));
  return s;
}

std::string RosCameraInfoSeed() {
  std::string s;
  Put<std::uint8_t>(&s, 2);
  Put<std::uint32_t>(&s, 480);
  Put<std::uint32_t>(&s, 640);
  Put<std::uint8_t>(&s, 0);  // plumb_bob
  Put<std::uint8_t>(&s, 5);
  for (int i = 0; i < 5; ++i) Put<double>(&s, 0.0);
  for (double k : {800.0, 0.0, 320.0, 0.0, 800.0, 240.0, 0.0, 0.0, 1.0}) Put<double>(&s, k);
  for (double r : {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0}) Put<double>(&s, r);
  for (double p : {800.0, 0.0, 320.0, -4.0, 0.0, 800.0, 240.0, 0.0, 0.0, 0.0, 1.0, 0.0}) {
    Put<double>(&s, p);
  }
  return s;
}

}  // namespace

const std::vector<Target>& Targets() {
  static const std::vector<Target> targets = {
      {"clouds", Clouds},          {"meshes", Meshes},
      {"camera_yaml", CameraYaml}, {"stereo_yaml", StereoYaml},
      {"lasso_json", LassoJson},   {"csv", Csv},
      {"desk_input", DeskInput},
#ifdef KEEPOUT_FUZZ_HAVE_ROS
      {"node_config", NodeConfig}, {"ros_messages", RosMessages},
#endif
  };
  return targets;
}

std::vector<std::pair<std::string, std::string>> Seeds(const std::string& target) {
  if (target == "clouds") {
    std::vector<std::pair<std::string, std::string>> seeds;
    for (const auto& [name, cloud] : {std::pair{"organised", SmallOrganisedCloud()},
                                      std::pair{"coloured", SmallColouredCloud()}}) {
      seeds.emplace_back(std::string(name) + "_ascii.ply", FormatPly(cloud, PlyFormat::kAscii));
      seeds.emplace_back(std::string(name) + "_binary.ply",
                         FormatPly(cloud, PlyFormat::kBinaryLittleEndian));
      seeds.emplace_back(std::string(name) + "_ascii.pcd", FormatPcd(cloud, PcdFormat::kAscii));
      seeds.emplace_back(std::string(name) + "_binary.pcd", FormatPcd(cloud, PcdFormat::kBinary));
    }
    return seeds;
  }
  if (target == "meshes") {
    const TriangleMesh mesh = Tetrahedron();
    return {{"tetra.ply", FormatPlyMesh(mesh)},
            {"tetra.obj", FormatObj(mesh)},
            {"tetra.stl", FormatStl(mesh)},
            {"tetra.vtk",
             "# vtk DataFile Version 3.0\ntetra\nASCII\nDATASET POLYDATA\nPOINTS 4 float\n"
             "0 0 0 0.01 0 0 0 0.01 0 0 0 0.01\nPOLYGONS 4 16\n3 0 2 1\n3 0 1 3\n3 0 3 2\n"
             "3 1 2 3\n"}};
  }
  if (target == "camera_yaml") {
    return {{"ros.yaml", FormatCameraYaml(Camera(), CameraYamlFlavour::kRos)},
            {"opencv.yaml", FormatCameraYaml(Camera(), CameraYamlFlavour::kOpenCv)}};
  }
  if (target == "stereo_yaml") {
    StereoRig rig = StereoRig::Rectified(Camera(), 0.005);
    rig.left = rig.right = Camera();
    rig.R = Eigen::AngleAxisd(0.01, Eigen::Vector3d::UnitY()).toRotationMatrix();
    return {{"stereo.yaml", FormatStereoRig(rig)}};
  }
  if (target == "lasso_json") {
    return {{"triangle.json", FormatLassoJson(Lasso::FromVertices({{2, 3}, {30.5, 4}, {15, 25}}))},
            {"star.json", FormatLassoJson(Lasso::FromVertices({{20, 2},
                                                               {24, 11},
                                                               {36, 12},
                                                               {27, 18},
                                                               {31, 28},
                                                               {20, 22},
                                                               {9, 28},
                                                               {13, 18},
                                                               {4, 12},
                                                               {16, 11}}))}};
  }
  if (target == "csv") {
    std::vector<TrialRow> rows(2);
    rows[0] = {Modality::kUnconstrained, "P01", 1, 6, 1.25, 3.5, 92.0, true, "person", 4};
    rows[1] = {Modality::kConstrained, "P 02, \"left\"", 2, 0, 0.0, 1.75, 101.5, false, "", 0};
    return {
        {"trials.csv", FormatTrialsCsv(rows)},
        {"trajectory.csv", "0, 0.01, 0.02, 0.05\n0.001,0.0101,0.02,0.0499\n\n0.002,nan,inf,-0\n"},
        {"axis.csv", "0,0,0,0.05,0,0,1\n0.5,0.001,0,0.05,0,0.7071,0.7071\n"}};
  }
  if (target == "desk_input") {
    return {{"session.txt",
             "# keepout desk input 1\n0 move 320 240\n0.25 key p\n0.5 button down\n"
             "0.516 move 330.5 241.25\n0.9 button up\n1 wheel -2\n1.1 clutch down\n"
             "1.2 clutch up\n1.3 key c\n1.4 key r\n2 key esc\n"}};
  }
  if (target == "node_config") {
    return {
        {"empty.yaml", "{}\n"},
        {"dvrk1.yaml", "profile: dvrk1\nmtm: MTML\npsm: PSM2\nhaptics:\n  kp: 500\n  kd: 5\n"},
        {"stereo.yaml", "input: stereo\nstereo:\n  num_disparities: 32\n  block_size: 7\n"},
        // dvrk_camera_registration's two files (the -dVRK one a bare fragment).
        {"registration-open-cv.json",
         "{\n\"base-frame\": {\"reference-frame\": \"camera\", \"transform\": [[0.0, -1.0, "
         "0.0, 0.05], [1.0, 0.0, 0.0, -0.02], [0.0, 0.0, 1.0, 0.15], [0.0, 0.0, 0.0, 1.0]]}\n}\n"},
        {"registration-dVRK.json",
         "\"base-frame\": {\"reference-frame\": \"camera\", \"transform\": [[0.0, 1.0, 0.0, "
         "-0.05], [-1.0, 0.0, 0.0, 0.02], [0.0, 0.0, 1.0, 0.15], [0.0, 0.0, 0.0, 1.0]]}\n"}};
  }
  if (target == "ros_messages") {
    return {{"cloud.bin", RosCloudSeed()},
            {"bgr8.bin", RosImageSeed(0, 3)},
            {"mono8.bin", RosImageSeed(4, 1)},
            {"camera_info.bin", RosCameraInfoSeed()}};
  }
  return {};
}

}  // namespace keepout::fuzz
