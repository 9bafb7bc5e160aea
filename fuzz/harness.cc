#include "fuzz/harness.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "apps/csv_rows.h"
#include "fuzz/checks.h"

#include "keepout/camera/camera_yaml.h"
#include "keepout/camera/stereo_rig.h"
#include "keepout/cloud/cloud_io.h"
#include "keepout/cloud/mesh_io.h"
#include "keepout/common/error.h"
#include "keepout/selection/lasso_json.h"
#include "keepout/selection/lasso_raster.h"
#include "keepout/selection/pnpoly.h"
#include "keepout/sim/desk_input.h"
#include "keepout/study/trial_table.h"

namespace keepout::fuzz {
namespace {

// Equal as stored: bit patterns, so that NaN equals NaN.
bool SameFloats(const std::vector<Eigen::Vector3f>& a, const std::vector<Eigen::Vector3f>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(Eigen::Vector3f)) == 0);
}

void CheckCloud(const PointCloud& cloud) {
  Expect(cloud.width * cloud.height == cloud.size(), "cloud: width x height != points");
  Expect(cloud.normals.empty() || cloud.normals.size() == cloud.size(), "cloud: normals");
  Expect(cloud.colors.empty() || cloud.colors.size() == cloud.size(), "cloud: colours");
  // Our binary PCD writer stores floats as they are: what was read must come back bit for bit.
  const PointCloud again = ParsePcd(FormatPcd(cloud, PcdFormat::kBinary));
  Expect(again.width == cloud.width && again.height == cloud.height, "cloud: PCD round trip size");
  Expect(SameFloats(again.points, cloud.points), "cloud: PCD round trip points");
  Expect(SameFloats(again.normals, cloud.normals), "cloud: PCD round trip normals");
  Expect(again.colors == cloud.colors, "cloud: PCD round trip colours");
}

void CheckMesh(const TriangleMesh& mesh) {
  for (const auto& t : mesh.triangles) {
    for (const std::uint32_t i : t) Expect(i < mesh.vertices.size(), "mesh: index past the vertices");
  }
  Expect(mesh.normals.empty() || mesh.normals.size() == mesh.vertices.size(), "mesh: normals");
  const TriangleMesh again = ParsePlyMesh(FormatPlyMesh(mesh));
  Expect(SameFloats(again.vertices, mesh.vertices), "mesh: PLY round trip vertices");
  Expect(again.triangles == mesh.triangles, "mesh: PLY round trip triangles");
}

bool NoDistortion(const CameraModel& c) {
  for (const double d : c.distortion) {
    if (d != 0) return false;
  }
  return true;
}

// The same camera: the same numbers, and the same distortion, where "none" and a model whose
// coefficients are all zero are the same (the ROS writer always names a model, as camera_info
// does: plumb_bob with five zeros).
bool SameCamera(const CameraModel& a, const CameraModel& b) {
  const bool same_distortion =
      (NoDistortion(a) && NoDistortion(b)) ||
      (a.distortion_model == b.distortion_model && a.distortion == b.distortion);
  return a.width == b.width && a.height == b.height && a.fx == b.fx && a.fy == b.fy &&
         a.cx == b.cx && a.cy == b.cy && a.skew == b.skew && same_distortion &&
         a.rectification == b.rectification && a.ProjectionOrDefault() == b.ProjectionOrDefault();
}

}  // namespace

int Clouds(std::string_view bytes) {
  int accepted = 0;
  const std::string text(bytes);
  accepted += Tolerate([&] { CheckCloud(ParsePly(text)); });
  accepted += Tolerate([&] { CheckCloud(ParsePcd(text)); });
  return accepted;
}

int Meshes(std::string_view bytes) {
  int accepted = 0;
  const std::string text(bytes);
  accepted += Tolerate([&] { CheckMesh(ParsePlyMesh(text)); });
  accepted += Tolerate([&] { CheckMesh(ParseObj(text)); });
  accepted += Tolerate([&] { CheckMesh(ParseStl(text)); });
  accepted += Tolerate([&] { CheckMesh(ParseLegacyVtk(text)); });
  return accepted;
}

int CameraYaml(std::string_view bytes) {
  int accepted = 0;
  const std::string text(bytes);
  for (const auto flavour : {CameraYamlFlavour::kRos, CameraYamlFlavour::kOpenCv}) {
    accepted += Tolerate([&] {
      const CameraModel camera = ParseCameraYaml(text, flavour);
      // Both writers keep every digit: what was read comes back exactly, in either flavour.
      for (const auto out : {CameraYamlFlavour::kRos, CameraYamlFlavour::kOpenCv}) {
        const CameraModel again = ParseCameraYaml(FormatCameraYaml(camera, out), out);
        Expect(SameCamera(again, camera), "camera: round trip");
      }
    });
  }
  (void)DetectCameraYamlFlavour(text);
  return accepted;
}

int StereoYaml(std::string_view bytes) {
  int accepted = 0;
  accepted += Tolerate([&] {
    const StereoRig rig = ParseStereoRig(std::string(bytes));
    const StereoRig again = ParseStereoRig(FormatStereoRig(rig));
    Expect(SameCamera(again.left, rig.left) && SameCamera(again.right, rig.right),
           "stereo: round trip cameras");
    Expect((again.T - rig.T).norm() <= 1e-12 * rig.T.norm(), "stereo: round trip T");
    Expect((again.R - rig.R).norm() <= 1e-9, "stereo: round trip R");
  });
  return accepted;
}

int LassoJson(std::string_view bytes) {
  int accepted = 0;
  accepted += Tolerate([&] {
    const Lasso lasso = ParseLassoJson(std::string(bytes));
    const Lasso again = ParseLassoJson(FormatLassoJson(lasso));
    Expect(again.vertices() == lasso.vertices(), "lasso: round trip");
    // The selection's exactness contract: the raster decides as PNPOLY does, on every pixel
    // centre of a small image and a margin around it, and at every vertex.
    const int width = 40, height = 30;
    const LassoRaster raster(lasso, width, height);
    const auto& vs = lasso.vertices();
    for (int v = -3; v < height + 3; ++v) {
      for (int u = -3; u < width + 3; ++u) {
        Expect(raster.Contains(u, v) == PnpolyContains(vs.data(), vs.size(), u, v),
               "lasso: raster differs from PNPOLY at a pixel");
      }
    }
    for (const auto& p : vs) {
      Expect(raster.Contains(p.x(), p.y()) == PnpolyContains(vs.data(), vs.size(), p.x(), p.y()),
             "lasso: raster differs from PNPOLY at a vertex");
    }
  });
  return accepted;
}

int DeskInput(std::string_view bytes) {
  return Tolerate([&] {
    const std::vector<DeskEvent> events = ParseDeskInput(bytes, "input");
    for (std::size_t i = 0; i < events.size(); ++i) {
      const DeskEvent& e = events[i];
      Expect(std::isfinite(e.t_s) && e.t_s >= 0, "desk input: a time that is not finite");
      Expect(i == 0 || events[i - 1].t_s <= e.t_s, "desk input: times decrease");
      Expect(e.px.allFinite(), "desk input: a position that is not finite");
    }
    Expect(ParseDeskInput(FormatDeskInput(events), "again") == events,
           "desk input: round trip through our writer");
  });
}

int Csv(std::string_view bytes) {
  int accepted = 0;
  const std::string text(bytes);
  accepted += Tolerate([&] {
    const std::vector<TrialRow> rows = ParseTrialsCsv(text);
    Expect(!rows.empty(), "trials: no rows but no error");
    std::string written;
    try {
      written = FormatTrialsCsv(rows);
    } catch (const InputError&) {
      return;  // a name our writer refuses (a line break in it): refused, not mangled
    }
    const std::vector<TrialRow> again = ParseTrialsCsv(written);
    Expect(again.size() == rows.size(), "trials: round trip rows");
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const TrialRow& a = rows[i];
      const TrialRow& b = again[i];
      Expect(a.modality == b.modality && a.participant == b.participant &&
                 a.repetition == b.repetition && a.collisions == b.collisions &&
                 a.collision_time_s == b.collision_time_s &&
                 a.healthy_removed_pct == b.healthy_removed_pct && a.task_time_s == b.task_time_s &&
                 a.completed == b.completed && a.source == b.source && a.order == b.order,
             "trials: round trip values");
    }
  });
  for (const int columns : {3, 4, 7}) {
    accepted += Tolerate([&] {
      for (const auto& row : apps::ParseNumberRows(text, "table.csv", columns, "columns")) {
        Expect(row.size() == static_cast<std::size_t>(columns), "number rows: column count");
      }
    });
  }
  return accepted;
}

}  // namespace keepout::fuzz
