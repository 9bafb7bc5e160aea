#include "keepout/selection/lasso_json.h"

#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "keepout/common/atomic_file.h"
#include "keepout/common/error.h"

namespace keepout {

Lasso ParseLassoJson(const std::string& text, const std::string& source) {
  try {
    nlohmann::json json;
    try {
      json = nlohmann::json::parse(text);
    } catch (const nlohmann::json::parse_error& e) {
      throw InputError(std::string("not valid JSON: ") + e.what());
    } catch (const nlohmann::json::exception& e) {  // e.g. a number beyond double (1e400)
      throw InputError(std::string("not readable JSON: ") + e.what());
    }
    if (!json.is_object() || !json.contains("vertices")) {
      throw InputError("expected an object with \"vertices\": [[u, v], ...]");
    }
    const nlohmann::json& list = json["vertices"];
    if (!list.is_array()) throw InputError("\"vertices\" must be an array of [u, v] pairs");
    std::vector<Eigen::Vector2d> vertices;
    for (std::size_t i = 0; i < list.size(); ++i) {
      const nlohmann::json& v = list[i];
      if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number()) {
        throw InputError("vertex " + std::to_string(i) + " is " + v.dump() + ", expected [u, v]");
      }
      vertices.emplace_back(v[0].get<double>(), v[1].get<double>());
    }
    return Lasso::FromVertices(vertices);
  } catch (const InputError& e) {
    throw InputError(source + ": " + e.what());
  }
}

Lasso ReadLassoJson(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path.string() + ": cannot open lasso file");
  std::stringstream text;
  text << in.rdbuf();
  return ParseLassoJson(text.str(), path.string());
}

std::string FormatLassoJson(const Lasso& lasso) {
  std::ostringstream out;
  out.precision(17);
  out << "{\"vertices\": [";
  for (std::size_t i = 0; i < lasso.size(); ++i) {
    out << (i ? ", " : "") << "[" << lasso.vertices()[i].x() << ", " << lasso.vertices()[i].y()
        << "]";
  }
  out << "]}\n";
  return out.str();
}

void WriteLassoJson(const std::filesystem::path& path, const Lasso& lasso) {
  const std::string text = FormatLassoJson(lasso);
  WriteFileAtomically(path, text);
}

}  // namespace keepout
