#pragma once

// The fuzzing harnesses: one per family of readers of untrusted bytes. Each feeds the bytes to
// the readers the CLI and the node use. The defined outcome for bad bytes is an InputError; any
// other exception, a crash, a hang or an absurd allocation is a defect. What a reader returns is
// checked for what it promises (a cloud's size, a mesh's indices, a lasso's exactness, a
// round trip through our own writer), so a silently wrong answer is a defect too.
//
// The same functions run in three places: the libFuzzer targets (fuzz/fuzz_target.cc, `make
// fuzz`), and the regression test (fuzz/test/), which replays the seeds and every input kept under
// fuzz/<target>/regressions/ in the ordinary and the sanitizer builds.
//
// Each returns how many of its readers accepted the input (0 when every one refused it).

#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace keepout::fuzz {

/// PLY and PCD clouds.
int Clouds(std::string_view bytes);
/// PLY, OBJ, STL and legacy VTK meshes.
int Meshes(std::string_view bytes);
/// Camera YAML, both flavours (ROS camera_info and OpenCV FileStorage).
int CameraYaml(std::string_view bytes);
/// A stereo rig's OpenCV YAML (K1 D1 K2 D2 R T).
int StereoYaml(std::string_view bytes);
/// The lasso JSON; a lasso read is rasterised and checked against PNPOLY.
int LassoJson(std::string_view bytes);
/// The trials CSV (`keepout analyze`) and the number tables (`keepout force`, `keepout closest`).
int Csv(std::string_view bytes);
/// The desk's input scripts (`keepout interactive --input-script`), with a round trip through
/// our writer.
int DeskInput(std::string_view bytes);
/// The node's YAML config.
int NodeConfig(std::string_view bytes);
/// PointCloud2, Image and CameraInfo messages built from the bytes, then converted.
int RosMessages(std::string_view bytes);

struct Target {
  const char* name;
  int (*run)(std::string_view);
};
/// Every harness of this build (RosMessages only where ROS 1 is built).
const std::vector<Target>& Targets();

/// Well-formed inputs for a target, made by our own writers: (file name, bytes).
std::vector<std::pair<std::string, std::string>> Seeds(const std::string& target);

}  // namespace keepout::fuzz
