#include "apps/trial_files.h"

#include <cmath>
#include <cstdio>

#include <nlohmann/json.hpp>

namespace keepout::apps {

TrialRow ToRow(const TrialResult& r) {
  return {r.modality,         std::to_string(r.participant), r.repetition,  r.collisions,
          r.collision_time_s, r.healthy_removed_pct,         r.task_time_s, r.completed,
          "simulated"};
}

std::string FormatReportJson(const std::vector<TrialResult>& results, double skill, unsigned seed,
                             const TissueMotion& motion) {
  nlohmann::ordered_json trials = nlohmann::ordered_json::array();
  for (const TrialResult& r : results) {
    nlohmann::ordered_json t;
    t["modality"] = ModalityName(r.modality);
    t["participant"] = r.participant;
    t["collisions"] = r.collisions;
    t["collision_time_s"] = r.collision_time_s;
    t["healthy_removed_pct"] = r.healthy_removed_pct;
    t["task_time_s"] = r.task_time_s;
    t["completed"] = r.completed;
    t["repetition"] = r.repetition;
    t["max_penetration_mm"] = r.max_penetration_m * 1e3;
    t["peak_force_N"] = r.peak_force_N;
    t["drawing_time_s"] = r.drawing_time_s;
    t["volume_points"] = r.volume_points;
    t["volume_error_p95_mm"] = r.volume_error_p95_m * 1e3;
    // Followed areas only (null otherwise): frame arrival to the loop's volume, p95.
    if (std::isfinite(r.volume_latency_p95_s)) {
      t["volume_latency_p95_ms"] = r.volume_latency_p95_s * 1e3;
    } else {
      t["volume_latency_p95_ms"] = nullptr;
    }
    t["followed_frames"] = r.followed_frames;
    t["lost_frames"] = r.lost_frames;
    trials.push_back(t);
  }
  nlohmann::ordered_json json;
  json["trials"] = trials;
  json["participant_skill"] = skill;
  json["seed"] = seed;
  nlohmann::ordered_json m;
  m["breathing_mm"] = motion.breathing_amplitude_m * 1e3;
  m["breathing_hz"] = motion.breathing_hz;
  m["deform_mm"] = motion.bulge_m * 1e3;
  m["camera_hz"] = motion.camera_hz;
  json["motion"] = m;
  return json.dump(2) + "\n";
}

std::string FormatTrajectoryCsv(const TrialResult& result, const TrialRecording& recording,
                                bool header) {
  std::string out;
  if (header) {
    out = "t,x,y,z,fx,fy,fz,distance,modality,volume_distance,cutting,colliding\n";
  }
  char line[256];
  for (const TrialSample& s : recording.samples) {
    std::snprintf(line, sizeof line, "%.3f,%.6f,%.6f,%.6f,%.5f,%.5f,%.5f,%.6f,%s,%.6g,%d,%d\n", s.t,
                  s.tool_C.x(), s.tool_C.y(), s.tool_C.z(), s.force_C.x(), s.force_C.y(),
                  s.force_C.z(), s.artery_clearance_m, ModalityName(result.modality),
                  std::isfinite(s.volume_distance_m) ? s.volume_distance_m : INFINITY,
                  s.cutting ? 1 : 0, s.colliding ? 1 : 0);
    out += line;
  }
  return out;
}

}  // namespace keepout::apps
