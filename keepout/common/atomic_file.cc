#include "keepout/common/atomic_file.h"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <string>

#include "keepout/common/error.h"

namespace keepout {

namespace {

std::filesystem::path TemporaryFor(const std::filesystem::path& path) {
  return path.parent_path() / (path.filename().string() + ".tmp-" + std::to_string(::getpid()));
}

// Writes the temporary file of `path` (removed again if that fails).
void WriteTemporary(const std::filesystem::path& path,
                    const std::function<void(std::ostream&)>& write) {
  const std::filesystem::path temporary = TemporaryFor(path);
  try {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) {
      throw InputError("cannot create '" + temporary.string() + "': " + std::strerror(errno));
    }
    write(out);
    out.flush();
    if (!out) throw InputError("cannot write '" + path.string() + "' (disk full?)");
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove(temporary, ignored);
    throw;
  }
}

void RenameIntoPlace(const std::filesystem::path& path) {
  const std::filesystem::path temporary = TemporaryFor(path);
  std::error_code error;
  std::filesystem::rename(temporary, path, error);
  if (error) {
    std::error_code ignored;
    std::filesystem::remove(temporary, ignored);
    throw InputError("cannot rename '" + temporary.string() + "' to '" + path.string() +
                     "': " + error.message());
  }
}

}  // namespace

void WriteFileAtomically(const std::filesystem::path& path,
                         const std::function<void(std::ostream&)>& write) {
  WriteTemporary(path, write);
  RenameIntoPlace(path);
}

void WriteFilesAtomically(
    const std::vector<std::pair<std::filesystem::path, std::string>>& files) {
  std::size_t written = 0;
  try {
    for (; written < files.size(); ++written) {
      const std::string& bytes = files[written].second;
      WriteTemporary(files[written].first, [&bytes](std::ostream& out) {
        out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
      });
    }
  } catch (...) {
    for (std::size_t i = 0; i < written; ++i) {
      std::error_code ignored;
      std::filesystem::remove(TemporaryFor(files[i].first), ignored);
    }
    throw;
  }
  for (std::size_t i = 0; i < files.size(); ++i) {
    try {
      RenameIntoPlace(files[i].first);
    } catch (...) {
      for (std::size_t k = i + 1; k < files.size(); ++k) {
        std::error_code ignored;
        std::filesystem::remove(TemporaryFor(files[k].first), ignored);
      }
      throw;
    }
  }
}

void WriteFileAtomically(const std::filesystem::path& path, std::string_view bytes) {
  WriteFileAtomically(path, [bytes](std::ostream& out) {
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  });
}

}  // namespace keepout
