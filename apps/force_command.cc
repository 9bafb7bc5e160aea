// `keepout force`: a tool trajectory through the haptic loop's own per-tick code, in simulated
// time, against a safety volume made of selected points or a mesh. For checking what the surgeon
// would feel, offline.

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/csv_rows.h"
#include "apps/keep_out_input.h"

#include "keepout/cloud/cloud_io.h"
#include "keepout/cloud/mesh_io.h"
#include "keepout/common/atomic_file.h"
#include "keepout/common/error.h"
#include "keepout/constraint/keep_out_solid.h"
#include "keepout/constraint/mesh_volume.h"
#include "keepout/haptics/haptic_controller.h"

namespace keepout::apps {
namespace {

struct Row {
  double t, x, y, z;
  bool has_axis;
  double ax, ay, az;
};

// Commas in the first non-blank line: 3 for t,x,y,z, 6 with the jaw axis.
int FirstLineCommas(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    return static_cast<int>(std::count(line.begin(), line.end(), ','));
  }
  return 3;
}

// Rows t,x,y,z or t,x,y,z,ax,ay,az; x, y, z may be nan or inf (a non-finite pose); t must be
// finite and not decrease; the axis, when given, is normalised (a zero or non-finite axis is a
// broken pose).
std::vector<Row> ReadTrajectory(const std::string& path) {
  std::vector<Row> rows;
  int number = 0;
  const bool axis = FirstLineCommas(path) == 6;
  for (const std::vector<double>& v :
       ReadNumberRows(path, axis ? 7 : 4, axis ? "t,x,y,z,ax,ay,az" : "t,x,y,z")) {
    ++number;
    if (!std::isfinite(v[0]) || (!rows.empty() && v[0] < rows.back().t)) {
      throw InputError(path + ": row " + std::to_string(number) +
                       ": time must be finite and not decrease");
    }
    Row row{v[0], v[1], v[2], v[3], axis, 0, 0, 0};
    if (axis) {
      const double norm = std::sqrt(v[4] * v[4] + v[5] * v[5] + v[6] * v[6]);
      // A zero axis stays zero: the controller takes it as a broken pose.
      if (norm > 0) {
        row.ax = v[4] / norm;
        row.ay = v[5] / norm;
        row.az = v[6] / norm;
      } else {
        row.ax = row.ay = row.az = NAN;
      }
    }
    rows.push_back(row);
  }
  if (rows.empty()) throw InputError(path + ": no trajectory rows");
  return rows;
}

}  // namespace

int RunForce(const ForceOptions& options) {
  const bool solid = WantsSolid(options.solid, options.volume_path, "--volume");
  const HapticConfig& config = options.haptics;
  config.Validate();
  const std::vector<Row> rows = ReadTrajectory(options.trajectory_path);
  std::unique_ptr<SafetyVolume> volume;
  std::string what;
  if (solid) {
    SolidSource source = options.solid;
    source.thickness_m = config.law.thickness_m;
    const TriangleMesh mesh = BuildSolidFromLasso(source, &what);
    volume = MakeKeepOutSolid(mesh);
  }
  // A PLY with faces is a mesh volume; otherwise the selected points are.
  std::string ext = std::filesystem::path(options.volume_path).extension().string();
  for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  if (!solid && (ext == ".ply" || ext == ".obj" || ext == ".stl")) {
    const TriangleMesh mesh = ReadMesh(options.volume_path);
    if (!mesh.triangles.empty()) {
      auto mesh_volume = std::make_unique<MeshVolume>(mesh, options.camera_origin);
      what = std::to_string(mesh_volume->triangle_count()) + " triangles";
      volume = std::move(mesh_volume);
    }
  }
  if (!volume) {
    const PointCloud cloud = ReadPointCloud(options.volume_path);
    auto point_volume = std::make_unique<PointSetVolume>(
        cloud.points, options.camera_origin, PointSetVolume::kDefaultEdgeFactor, cloud.normals);
    what = std::to_string(point_volume->size()) + " points";
    volume = std::move(point_volume);
  }
  HapticController controller(config);

  // Tick from the first row to the last; at each tick the pose is the latest row at or before it
  // (its time is the pose's stamp), as a pose stream would deliver it. The loop's simulated clock
  // runs 1 s ahead of the trajectory's, so that no stamp is 0 (the watchdog's "no pose yet").
  constexpr double kClockOffset = 1.0;
  const double period = 1.0 / config.rate_hz;
  const double t0 = rows.front().t, t1 = rows.back().t;
  // One output row a tick: an hour at 1 kHz is 3.6 M rows (about 200 MB). A longer span (a time
  // of -1e300, or a 10^5 s gap) is an error before anything is converted or reserved.
  constexpr double kMaxSpan_s = 3600;
  if (!(t1 - t0 <= kMaxSpan_s)) {
    char span[160];
    std::snprintf(span, sizeof span, "spans %.6g s (from %.6g to %.6g s); at most %.0f s", t1 - t0,
                  t0, t1, kMaxSpan_s);
    throw InputError(options.trajectory_path + ": the trajectory " + span +
                     " are run at a time: split it");
  }
  const std::size_t ticks = static_cast<std::size_t>(std::floor((t1 - t0) / period + 1e-9)) + 1;
  std::string csv;
  csv.reserve(ticks * 64);
  std::size_t next = 0;
  ToolSample tool;
  char line[160];
  for (std::size_t k = 0; k < ticks; ++k) {
    const double t = t0 + static_cast<double>(k) * period;
    while (next < rows.size() && rows[next].t <= t + 1e-12) {
      tool.stamp_s = rows[next].t - t0 + kClockOffset;
      tool.p_CT.x = rows[next].x;
      tool.p_CT.y = rows[next].y;
      tool.p_CT.z = rows[next].z;
      tool.has_axis = rows[next].has_axis;
      tool.axis_C.x = rows[next].ax;
      tool.axis_C.y = rows[next].ay;
      tool.axis_C.z = rows[next].az;
      ++next;
    }
    const HapticOutput out = controller.Step(t - t0 + kClockOffset, tool, volume.get());
    // + 0.0 prints a zero force as 0, not -0.
    std::snprintf(line, sizeof line, "%.6f,%.9g,%.9g,%.9g,%.9g\n", t, out.f_C.x() + 0.0,
                  out.f_C.y() + 0.0, out.f_C.z() + 0.0, out.d_m);
    csv += line;
  }
  WriteFileAtomically(options.out_path, csv);
  std::printf("%zu ticks at %.0f Hz over %.3f s against %s -> %s\n", ticks, config.rate_hz, t1 - t0,
              what.c_str(), options.out_path.c_str());
  return 0;
}

}  // namespace keepout::apps
