#pragma once
// The one check every file pivotal reads goes through before it is opened:
// a path that is not a regular file (a folder, a pipe without a writer, a
// terminal, a symlink loop) gets its own message instead of "empty file",
// "no such file" or a read that never returns.

#include <cstddef>
#include <cstdint>
#include <string>

namespace pivotal::io {

/// Throws InputError naming `path` unless it names a regular file: missing
/// ("no such file"), a link to nothing, a symlink loop, a folder, a FIFO, a
/// device or a socket each say so, with `what` ("a tool file") as what was
/// expected. Returns its size in bytes. Follows symlinks to regular files.
std::uint64_t requireRegularFile(const std::string& path, const std::string& what);

/// requireRegularFile, then the whole file, for formats that are small by
/// nature (tool files, landmark files, markups, configs): a file over
/// `max_bytes` is refused before it is read ("larger than N MiB: not <what>").
std::string readSmallFile(const std::string& path, const std::string& what, std::size_t max_bytes);

/// One streamed pass over a text file in 1 MiB chunks, before any parser
/// holds it: an InputError naming the line at the first NUL byte ("binary
/// bytes in <what>": a sparse or binary file) or at a line longer than
/// `max_line_bytes`. Memory stays at the chunk whatever the file's size.
void requireTextLines(const std::string& path, const std::string& what, std::size_t max_line_bytes);

}  // namespace pivotal::io
