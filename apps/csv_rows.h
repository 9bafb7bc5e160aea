#pragma once

#include <string>
#include <vector>

namespace keepout::apps {

/// Reads a CSV of numbers with no header: every non-blank line must hold exactly `columns`
/// comma-separated numbers (spaces around them allowed; `nan` and `inf` are numbers). `layout`
/// names the columns for the error message, for example "x,y,z".
/// @throws InputError naming the file, the line and what was expected.
std::vector<std::vector<double>> ReadNumberRows(const std::string& path, int columns,
                                                const std::string& layout);
/// The same for the file's text; `path` names it in the errors.
std::vector<std::vector<double>> ParseNumberRows(const std::string& text, const std::string& path,
                                                 int columns, const std::string& layout);

}  // namespace keepout::apps
