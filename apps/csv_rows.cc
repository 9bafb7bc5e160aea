#include "apps/csv_rows.h"

#include <charconv>
#include <fstream>
#include <sstream>

#include "keepout/common/error.h"

namespace keepout::apps {

std::vector<std::vector<double>> ParseNumberRows(const std::string& text, const std::string& path,
                                                 int columns, const std::string& layout) {
  std::istringstream in(text);
  std::vector<std::vector<double>> rows;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    std::vector<double> row(static_cast<std::size_t>(columns));
    std::size_t start = 0;
    for (int k = 0; k < columns; ++k) {
      const std::size_t comma = k + 1 < columns ? line.find(',', start) : line.size();
      std::string field = comma == std::string::npos ? "" : line.substr(start, comma - start);
      field.erase(0, field.find_first_not_of(" \t"));
      field.erase(field.find_last_not_of(" \t") + 1);
      const char* first = field.data();
      if (!field.empty() && field[0] == '+') ++first;
      const auto [ptr, error] = std::from_chars(first, field.data() + field.size(), row[k]);
      if (comma == std::string::npos || field.empty() || error != std::errc() ||
          ptr != field.data() + field.size()) {
        std::string message = path;
        message += ": line ";
        message += std::to_string(number);
        message += ": expected ";
        message += layout;
        message += ", got '";
        message += line;
        message += "'";
        throw InputError(message);
      }
      start = comma + 1;
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

std::vector<std::vector<double>> ReadNumberRows(const std::string& path, int columns,
                                                const std::string& layout) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw InputError(path + ": cannot read");
  return ParseNumberRows(text.str(), path, columns, layout);
}

}  // namespace keepout::apps
