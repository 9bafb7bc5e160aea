#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace keepout {

/// Runs `gnuplot script` (no shell), its output logged beside the script. The script writes each
/// figure under `name.tmp`; once gnuplot has succeeded they are renamed to their names, so a
/// failure leaves no half-written figure.
/// @throws InputError if gnuplot is missing (saying how to install it) or fails (with its
///         message on one line).
void RunGnuplot(const std::filesystem::path& script,
                const std::vector<std::filesystem::path>& figures,
                const std::string& gnuplot = "gnuplot");

/// A string as a gnuplot double-quoted literal.
std::string GnuplotQuoted(const std::string& s);

}  // namespace keepout
