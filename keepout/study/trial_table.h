#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "keepout/common/modality.h"

namespace keepout {

/// One trial of a user study, simulated or recorded from real users (thesis §4.2).
struct TrialRow {
  Modality modality = Modality::kUnconstrained;
  std::string participant;  ///< any label: "3", "P03"
  int repetition = 1;
  int collisions = 0;
  double collision_time_s = 0;
  double healthy_removed_pct = 0;
  double task_time_s = 0;
  bool completed = true;
  /// Who did it: "person" (keepout interactive, keepout_node's task mode), "simulated" (the
  /// study's simulated surgeon); empty when the CSV does not say.
  std::string source;
  /// The trial's place in its participant's protocol (1 for the first test trial), 0 when none.
  int order = 0;
};

/// CSV with a header: modality, participant, repetition, collisions, collision_time_s,
/// healthy_removed_pct, task_time_s, completed (true/false), source, order.
std::string FormatTrialsCsv(const std::vector<TrialRow>& rows);
/// Columns may come in any order and others are ignored; repetition (default 1), completed
/// (default true), source (default empty) and order (default 0) may be missing.
/// @throws InputError naming the line and column of anything malformed: a missing column, an
///         unknown modality, a value that is not a finite number (or not a count), no rows.
std::vector<TrialRow> ParseTrialsCsv(const std::string& text, const std::string& source = "CSV");
std::vector<TrialRow> ReadTrialsCsv(const std::filesystem::path& path);
/// Writes atomically.
void WriteTrialsCsv(const std::filesystem::path& path, const std::vector<TrialRow>& rows);
/// Appends one row to the CSV at `path` (created when missing), atomically: a crash leaves the
/// old table or the new one. @throws InputError if the existing file is not a trials CSV.
void AppendTrialsCsv(const std::filesystem::path& path, const TrialRow& row);

}  // namespace keepout
