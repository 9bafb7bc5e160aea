#include "keepout/common/atomic_file.h"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <string>

#include "keepout/common/error.h"

namespace keepout {

void WriteFileAtomically(const std::filesystem::path& path,
                         const std::function<void(std::ostream&)>& write) {
  namespace fs = std::filesystem;
  const fs::path temporary =
      path.parent_path() / (path.filename().string() + ".tmp-" + std::to_string(::getpid()));
  try {
    {
      std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
      if (!out) {
        throw InputError("cannot create '" + temporary.string() + "': " + std::strerror(errno));
      }
      write(out);
      out.flush();
      if (!out) throw InputError("cannot write '" + path.string() + "' (disk full?)");
    }
    std::error_code error;
    fs::rename(temporary, path, error);
    if (error) {
      throw InputError("cannot rename '" + temporary.string() + "' to '" + path.string() +
                       "': " + error.message());
    }
  } catch (...) {
    std::error_code ignored;
    fs::remove(temporary, ignored);
    throw;
  }
}

void WriteFileAtomically(const std::filesystem::path& path, std::string_view bytes) {
  WriteFileAtomically(path, [bytes](std::ostream& out) {
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  });
}

}  // namespace keepout
