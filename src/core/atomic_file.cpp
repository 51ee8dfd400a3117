// AtomicFileWriter and write_file_atomically: temporary file + fsync + rename (POSIX).
#include "magrec/core/atomic_file.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <utility>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "magrec/core/error.hpp"

namespace magrec {

AtomicFileWriter::AtomicFileWriter(std::string path) : path_(std::move(path)) {
  const std::filesystem::path target(path_);
  const std::filesystem::path dir = target.has_parent_path() ? target.parent_path() : std::filesystem::path(".");
  temp_ = (dir / ("." + target.filename().string() + ".tmpXXXXXX")).string();
  fd_ = mkstemp(temp_.data());
  if (fd_ < 0)
    throw InputError(InputLocation{path_, 0, ""}, std::string("cannot create a file here: ") + std::strerror(errno));
}

AtomicFileWriter::~AtomicFileWriter() {
  if (fd_ < 0) return;
  ::close(fd_);
  std::remove(temp_.c_str());
}

void AtomicFileWriter::fail(const std::string& what) {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  std::remove(temp_.c_str());
  throw InputError(InputLocation{path_, 0, ""}, what);
}

void AtomicFileWriter::write(std::string_view content) {
  if (fd_ < 0) throw InputError(InputLocation{path_, 0, ""}, "written after commit");
  std::size_t written = 0;
  while (written < content.size()) {
    const ssize_t n = ::write(fd_, content.data() + written, content.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail(std::string("write failed: ") + std::strerror(errno));
    }
    written += static_cast<std::size_t>(n);
  }
}

void AtomicFileWriter::commit() {
  if (fd_ < 0) throw InputError(InputLocation{path_, 0, ""}, "committed twice");
  fchmod(fd_, 0644);
  if (::fsync(fd_) != 0) fail("cannot flush the file to disk");
  const int fd = fd_;
  fd_ = -1;  // closed below whatever happens: fail() must not close it again
  if (::close(fd) != 0) fail("cannot flush the file to disk");
  if (std::rename(temp_.c_str(), path_.c_str()) != 0)
    fail(std::string("cannot rename into place: ") + std::strerror(errno));
}

void write_file_atomically(const std::string& path, std::string_view content) {
  AtomicFileWriter file(path);
  file.write(content);
  file.commit();
}

}  // namespace magrec
