#pragma once
// SHA-256 of inputs for run.json provenance and skip-unchanged (OpenSSL EVP).

#include <cstdint>
#include <string>

namespace pivotal::io {

struct FileDigest {
  std::uint64_t size_bytes = 0;  ///< file size; for a folder, the sum over its files
  std::string sha256;            ///< lower-case hex
};

/// SHA-256 of a string, lower-case hex.
std::string sha256Hex(const std::string& data);

/// SHA-256 of a file's bytes, read in blocks. A folder (a 4x4 matrix
/// recording) is hashed as the SHA-256 of "name sha256\n" over its regular
/// files in name order. Throws InputError naming the path when unreadable.
FileDigest digestFile(const std::string& path);

}  // namespace pivotal::io
