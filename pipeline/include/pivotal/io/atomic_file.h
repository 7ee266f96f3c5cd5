#pragma once
// Outputs are written to a temporary file beside the target and renamed over
// it only once complete, so an interrupted run never leaves a truncated file
// that looks complete.

#include <string>

namespace pivotal::io {

/// Writes `content` to `path` atomically (temporary file, flush, rename).
/// Creates missing parent folders. Throws InputError naming the path on any
/// failure (full disk, no permission), removing the temporary file.
void writeFileAtomic(const std::string& path, const std::string& content);

/// Fault tests: PIVOTAL_TEST_FAIL_WRITES_AFTER=N makes every file writer
/// fail with ENOSPC once N bytes of a file are written, as a full disk does.
/// -1 when unset.
long long testFailWritesAfter();

/// Lower-cased extension including compound PLUS ones: ".igs.mha", ".seq.mha",
/// ".mrk.json", else the last one (".json", ".xml").
std::string outputExtension(const std::string& path);

}  // namespace pivotal::io
