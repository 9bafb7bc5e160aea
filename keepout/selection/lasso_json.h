#pragma once

#include <filesystem>
#include <string>

#include "keepout/selection/lasso.h"

namespace keepout {

/// A lasso as JSON: `{"vertices": [[u, v], ...]}` in pixels (the centre of the top-left pixel is
/// (0, 0)). Reading validates it like Lasso::FromVertices.
/// @throws InputError naming the file and the problem (bad JSON, a vertex that is not [u, v]).
Lasso ReadLassoJson(const std::filesystem::path& path);
Lasso ParseLassoJson(const std::string& text, const std::string& source = "lasso JSON");

/// Writes atomically, with enough digits to read back exactly.
std::string FormatLassoJson(const Lasso& lasso);
void WriteLassoJson(const std::filesystem::path& path, const Lasso& lasso);

}  // namespace keepout
