// Writing an output file atomically: the content goes to a temporary file in the same directory,
// which is then renamed over the target, so an interrupted run never leaves a half-written file.
#pragma once

#include <string>
#include <string_view>

namespace magrec {

// A file written piece by piece (a large table never held whole in memory) and renamed into
// place by commit(). Destroyed without commit(), it removes its temporary and leaves the target
// as it was. Every method throws InputError naming the target when the file cannot be written.
class AtomicFileWriter {
 public:
  explicit AtomicFileWriter(std::string path);
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;
  ~AtomicFileWriter();

  void write(std::string_view content);
  void commit();  // fsync, then rename over the target

 private:
  void fail(const std::string& what);
  std::string path_, temp_;
  int fd_ = -1;
};

// The whole content at once. Throws InputError naming `path` when the file cannot be written.
void write_file_atomically(const std::string& path, std::string_view content);

}  // namespace magrec
