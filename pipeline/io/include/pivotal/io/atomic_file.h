#pragma once
// Outputs are written to a temporary file beside the target and renamed over
// it only once complete, so an interrupted run never leaves a truncated file
// that looks complete. An output that is a symbolic link is written through
// it: the temporary file sits beside the link's final target, which gets the
// new content, and the link stays a link. An output that exists and is not a
// regular file (a folder, a FIFO, a device) is refused.

#include <cstddef>
#include <optional>
#include <string>

namespace pivotal::io {

/// A file written atomically in pieces: append() as often as needed, then
/// commit() renames it over the target (outputTarget(path)). Destroyed
/// without commit() (an exception on the way), it removes its temporary
/// file, `<target>.tmp.<pid>.<n>`; temporary files of the same target that a
/// process now dead left (a run killed with SIGKILL) are removed when it
/// opens. A file rewritten keeps its permission bits. Creates missing parent
/// folders. Throws InputError naming the path on any failure.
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
  std::string path_, target_, tmp_;
  int fd_ = -1;
  long long written_ = 0;
  long long fail_after_ = -1;
};

/// Writes `content` to `path` atomically (temporary file, flush, rename).
/// Creates missing parent folders. Throws InputError naming the path on any
/// failure (full disk, no permission), removing the temporary file.
void writeFileAtomic(const std::string& path, const std::string& content);

/// `path` with its chain of symbolic links followed (dangling or not), as
/// is; `path` itself when it is no link or the links loop. Touches nothing.
std::string linkTarget(const std::string& path);

/// What outputTarget() checks, without making a folder: the target of
/// `path`'s links, once it is known to be a regular file or none, in a folder
/// that exists or can be made (none of its folders is a file). Throws
/// InputError as outputTarget() does; commands call it for every output
/// before any work.
std::string checkOutputPath(const std::string& path);

/// Where an output named `path` is written: `path`, or when it is a symbolic
/// link (or a chain of them, dangling or not) the file it finally names.
/// Creates the target's missing parent folders; a folder that cannot be made
/// names its cause (`cannot create folder D: Permission denied`, `... F is a
/// file, not a folder`). Throws InputError when the target exists and is not
/// a regular file (a folder, FIFO, device or socket: never opened, so a FIFO
/// without a reader cannot block), or when the links loop.
std::string outputTarget(const std::string& path);

/// What makes a file itself, whatever names it has: its device and inode.
struct FileId {
  unsigned long long device = 0, inode = 0;
  bool operator<(const FileId& o) const { return device != o.device ? device < o.device : inode < o.inode; }
  bool operator==(const FileId& o) const { return device == o.device && inode == o.inode; }
};

/// The identity of the file `path` names (symbolic links followed); nullopt
/// when there is none.
std::optional<FileId> fileIdentity(const std::string& path);

/// `a` and `b` name the same existing file (the same device and inode, so
/// also through symbolic and hard links). False when either does not exist.
bool sameFile(const std::string& a, const std::string& b);

/// Two outputs that would be written as one file: the same existing file
/// (sameFile), or the same target not yet there (outputTarget's chain of
/// links followed, the folders made absolute and normalised).
bool sameOutput(const std::string& a, const std::string& b);

/// A temporary name beside `target` that carries this process's id,
/// `<target>.tmp.<pid>.<n>`: what removeStaleTemporaries() recognises.
std::string temporaryPathFor(const std::string& target);

/// Removes the temporary files `<target>.tmp.<pid>.<n>` beside `target` whose
/// process is dead (kill(pid, 0) fails with ESRCH), never those of a live
/// process (another run writing the same output). Returns how many it removed.
int removeStaleTemporaries(const std::string& target);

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
