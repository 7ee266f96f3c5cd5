#pragma once
// Outputs are written to a temporary file beside the target and renamed over
// it only once complete, so an interrupted run never leaves a truncated file
// that looks complete.

#include <cstddef>
#include <string>

namespace pivotal::io {

/// A file written atomically in pieces: append() as often as needed, then
/// commit() renames it over the target. Destroyed without commit() (an
/// exception on the way), it removes its temporary file. Creates missing
/// parent folders. Throws InputError naming the path on any failure.
class AtomicFileWriter {
 public:
  explicit AtomicFileWriter(const std::string& path);
  ~AtomicFileWriter();
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;
  void append(const char* data, std::size_t n);
  void commit();  ///< flush to disk, rename over the target

 private:
  [[noreturn]] void fail(int err);
  std::string path_, tmp_;
  int fd_ = -1;
  long long written_ = 0;
  long long fail_after_ = -1;
};

/// Writes `content` to `path` atomically (temporary file, flush, rename).
/// Creates missing parent folders. Throws InputError naming the path on any
/// failure (full disk, no permission), removing the temporary file.
void writeFileAtomic(const std::string& path, const std::string& content);

/// Fault tests: after setWriteFaultForTesting(N), every file writer opened
/// from then on (AtomicFileWriter, the PLUS recorder) fails with ENOSPC once
/// N bytes of its file are written, as a full disk does; -1 (the default)
/// turns it off. Library code never reads the environment: the program sets
/// this from PIVOTAL_TEST_FAIL_WRITES_AFTER (apps/main.cpp), so that a test
/// can fill the disk of a child process.
void setWriteFaultForTesting(long long after_bytes);
long long writeFaultForTesting();

/// Lower-cased extension including compound PLUS ones: ".igs.mha", ".seq.mha",
/// ".mrk.json", else the last one (".json", ".xml").
std::string outputExtension(const std::string& path);

}  // namespace pivotal::io
