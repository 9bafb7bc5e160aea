#pragma once
// Progress of long work, for a person at a terminal.

#include <cstddef>
#include <string>

namespace keepout::apps {

/// A one-line progress bar on stderr: "label [#####.....] 12/60".
void Progress(const std::string& label, std::size_t done, std::size_t total);

}  // namespace keepout::apps
