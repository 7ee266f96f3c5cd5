#include "pivotal/io/file_hash.h"

#include <openssl/evp.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <memory>
#include <vector>

#include "pivotal/io/error.h"

namespace pivotal::io {
namespace {

struct CtxFree {
  void operator()(EVP_MD_CTX* c) const { EVP_MD_CTX_free(c); }
};

class Sha256 {
 public:
  Sha256() : ctx_(EVP_MD_CTX_new()) {
    if (!ctx_ || EVP_DigestInit_ex(ctx_.get(), EVP_sha256(), nullptr) != 1)
      throw std::runtime_error("OpenSSL: cannot initialise SHA-256");
  }
  void update(const char* data, std::size_t n) {
    if (EVP_DigestUpdate(ctx_.get(), data, n) != 1) throw std::runtime_error("OpenSSL: SHA-256 update failed");
  }
  std::string hex() {
    unsigned char md[EVP_MAX_MD_SIZE];
    unsigned int len = 0;
    if (EVP_DigestFinal_ex(ctx_.get(), md, &len) != 1) throw std::runtime_error("OpenSSL: SHA-256 final failed");
    static const char* digits = "0123456789abcdef";
    std::string out;
    for (unsigned int i = 0; i < len; ++i) {
      out += digits[md[i] >> 4];
      out += digits[md[i] & 15];
    }
    return out;
  }

 private:
  std::unique_ptr<EVP_MD_CTX, CtxFree> ctx_;
};

FileDigest digestRegular(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throwInputError(path, 0, "cannot open the file to hash it");
  Sha256 h;
  FileDigest d;
  std::vector<char> buf(1 << 16);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    const std::streamsize n = in.gcount();
    if (n <= 0) break;
    h.update(buf.data(), static_cast<std::size_t>(n));
    d.size_bytes += static_cast<std::uint64_t>(n);
  }
  if (in.bad()) throwInputError(path, 0, "read error while hashing");
  d.sha256 = h.hex();
  return d;
}

}  // namespace

std::string sha256Hex(const std::string& data) {
  Sha256 h;
  h.update(data.data(), data.size());
  return h.hex();
}

FileDigest digestFile(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(path, ec)) return digestRegular(path);
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(path, ec))
    if (e.is_regular_file()) files.push_back(e.path());
  if (ec) throwInputError(path, 0, "cannot list the folder to hash it");
  std::sort(files.begin(), files.end());
  std::string listing;
  FileDigest d;
  for (const auto& f : files) {
    const FileDigest fd = digestRegular(f.string());
    listing += f.filename().string() + " " + fd.sha256 + "\n";
    d.size_bytes += fd.size_bytes;
  }
  d.sha256 = sha256Hex(listing);
  return d;
}

}  // namespace pivotal::io
