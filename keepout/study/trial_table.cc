#include "keepout/study/trial_table.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <string_view>

#include "keepout/common/atomic_file.h"
#include "keepout/common/contract.h"
#include "keepout/common/error.h"

namespace keepout {
namespace {

// RFC 4180 fields: a quoted field is kept as it is (commas, doubled quotes, CR, spaces at its
// ends); an unquoted one is trimmed of spaces and tabs, and a CR outside quotes (a CRLF line
// end) is dropped.
std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  bool quoted = false, was_quoted = false;
  auto end_field = [&] {
    if (!was_quoted) {
      const auto first = field.find_first_not_of(" \t");
      const auto last = field.find_last_not_of(" \t");
      field = first == std::string::npos ? "" : field.substr(first, last - first + 1);
    }
    fields.push_back(field);
    field.clear();
    was_quoted = false;
  };
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        field += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        field += c;
      }
    } else if (c == '"') {
      // Spaces before the opening quote are not part of the field.
      if (!was_quoted && field.find_first_not_of(" \t") == std::string::npos) field.clear();
      quoted = was_quoted = true;
    } else if (c == ',') {
      end_field();
    } else if (c != '\r' && !(was_quoted && (c == ' ' || c == '\t'))) {
      field += c;
    }
  }
  end_field();
  return fields;
}

// Error messages built inside the row loop, without temporaries.
std::string Join(std::initializer_list<std::string_view> parts) {
  std::string out;
  for (const std::string_view part : parts) out.append(part);
  return out;
}

// Values are written as the shortest text that reads back as the same double (ShowValue): a
// table that is read again, by `keepout analyze` or by anyone's script, must hold the values that
// were measured ("%.6g" rounded 101.2345678 s to 101.235).
std::string Number(double v) { return ShowValue(v); }

// A text field as RFC 4180 writes it. One row a line: a line break cannot be written (a CR can,
// quoted). Quoted when it holds a comma, a quote or a CR, or starts or ends with a space or tab
// (an unquoted field is trimmed).
std::string Field(const std::string& text, const char* name) {
  if (text.find('\n') != std::string::npos) {
    throw InputError(std::string(name) + " '" + text.substr(0, text.find('\n')) +
                     "...' holds a line break");
  }
  const bool padded =
      !text.empty() && (std::string(" \t").find(text.front()) != std::string::npos ||
                        std::string(" \t").find(text.back()) != std::string::npos);
  if (text.find_first_of(",\"\r") == std::string::npos && !padded) return text;
  std::string escaped = "\"";
  for (const char c : text) escaped += c == '"' ? std::string("\"\"") : std::string(1, c);
  return escaped + "\"";
}

}  // namespace

std::string FormatTrialsCsv(const std::vector<TrialRow>& rows) {
  std::string out =
      "modality,participant,repetition,collisions,collision_time_s,healthy_removed_pct,"
      "task_time_s,completed,source,order\n";
  for (const TrialRow& r : rows) {
    const std::string participant = Field(r.participant, "participant");
    const std::string source = Field(r.source, "source");
    out += std::string(ModalityName(r.modality)) + "," + participant + "," +
           std::to_string(r.repetition) + "," + std::to_string(r.collisions) + "," +
           Number(r.collision_time_s) + "," + Number(r.healthy_removed_pct) + "," +
           Number(r.task_time_s) + "," + (r.completed ? "true" : "false") + "," + source + "," +
           std::to_string(r.order) + "\n";
  }
  return out;
}

std::vector<TrialRow> ParseTrialsCsv(const std::string& text, const std::string& source) {
  std::istringstream in(text);
  std::string line;
  int number = 0;
  std::map<std::string, std::size_t> column;
  while (std::getline(in, line)) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::vector<std::string> names = SplitCsvLine(line);
    for (std::size_t i = 0; i < names.size(); ++i) column[names[i]] = i;
    break;
  }
  if (column.empty()) throw InputError(source + ": empty, expected a header line");
  for (const char* required : {"modality", "participant", "collisions", "collision_time_s",
                               "healthy_removed_pct", "task_time_s"}) {
    if (!column.count(required)) {
      throw InputError(source + ": the header has no '" + required + "' column");
    }
  }
  std::vector<TrialRow> rows;
  while (std::getline(in, line)) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::vector<std::string> fields = SplitCsvLine(line);
    const std::string where = source + ": line " + std::to_string(number);
    auto field = [&](const std::string& name) -> const std::string& {
      const std::size_t i = column.at(name);
      if (i >= fields.size()) throw InputError(Join({where, ": no '", name, "' value"}));
      return fields[i];
    };
    auto real = [&](const std::string& name, double min = 0) {
      const std::string& s = field(name);
      char* end = nullptr;
      const double v = std::strtod(s.c_str(), &end);
      if (s.empty() || *end != '\0' || !std::isfinite(v) || v < min) {
        throw InputError(Join({where, ": ", name, " '", s, "' is not a finite number >= ",
                               min == 0 ? "0" : "-100"}));
      }
      return v;
    };
    auto count = [&](const std::string& name) {
      const double v = real(name);
      if (v != std::floor(v) || v > 1e9) {
        throw InputError(Join({where, ": ", name, " '", field(name), "' is not a whole number"}));
      }
      return static_cast<int>(v);
    };
    TrialRow row;
    const std::optional<Modality> modality = ParseModality(field("modality"));
    if (!modality) {
      throw InputError(where + ": modality '" + field("modality") +
                       "' is neither 'unconstrained' nor 'constrained'");
    }
    row.modality = *modality;
    row.participant = field("participant");
    if (row.participant.empty()) throw InputError(where + ": the participant is empty");
    if (column.count("repetition")) row.repetition = count("repetition");
    row.collisions = count("collisions");
    row.collision_time_s = real("collision_time_s");
    // Eq. 4.1, (A_s − A_t) / A_t: negative when the cut entered the tumour, never below −100.
    row.healthy_removed_pct = real("healthy_removed_pct", -100);
    row.task_time_s = real("task_time_s");
    if (column.count("completed")) {
      const std::string& c = field("completed");
      if (c == "true" || c == "1") {
        row.completed = true;
      } else if (c == "false" || c == "0") {
        row.completed = false;
      } else {
        throw InputError(Join({where, ": completed '", c, "' is neither true nor false"}));
      }
    }
    if (column.count("source")) row.source = field("source");
    if (column.count("order")) row.order = count("order");
    rows.push_back(row);
  }
  if (rows.empty()) throw InputError(source + ": no trials after the header");
  return rows;
}

std::vector<TrialRow> ReadTrialsCsv(const std::filesystem::path& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) throw InputError(path.string() + ": cannot open");
  std::ostringstream text;
  text << file.rdbuf();
  return ParseTrialsCsv(text.str(), path.string());
}

void WriteTrialsCsv(const std::filesystem::path& path, const std::vector<TrialRow>& rows) {
  WriteFileAtomically(path, FormatTrialsCsv(rows));
}

void AppendTrialsCsv(const std::filesystem::path& path, const TrialRow& row) {
  std::vector<TrialRow> rows;
  if (std::filesystem::exists(path)) rows = ReadTrialsCsv(path);
  rows.push_back(row);
  WriteTrialsCsv(path, rows);
}

}  // namespace keepout
