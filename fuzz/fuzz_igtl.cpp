// OpenIGTLink message handling on arbitrary bytes: the stream a server sends,
// cut into messages as the live client cuts it (header check first, then
// the body through libopenigtlink). Every pose called OK must be usable.
#include <cstdint>
#include <string>

#include "igtl_link.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pivotal::io::detail;
  static IgtlDecoder decoder;
  pivotal::io::IgtlCounts counts;
  IgtlMessage message;
  std::string why;
  std::size_t at = 0;
  while (size - at >= kIgtlHeaderBytes) {
    const unsigned char* header = data + at;
    at += kIgtlHeaderBytes;
    const HeaderCheck check = checkHeader(header, counts);
    if (check.action == HeaderCheck::kResync) break;  // the client reconnects
    if (check.body_size > size - at) break;           // the server died mid-message
    const unsigned char* body = data + at;
    at += static_cast<std::size_t>(check.body_size);
    if (check.action == HeaderCheck::kSkip) continue;
    if (decoder.decode(header, body, check.body_size, message, counts, why) != ReadResult::kMessage) continue;
    for (const IgtlPose& p : message.poses) {
      if (p.status != pivotal::PoseStatus::kOk) continue;
      const auto& r = p.tracker_from_tool.linear();
      if (!p.tracker_from_tool.matrix().allFinite() || !((r.transpose() * r).isIdentity(1e-6))) __builtin_trap();
    }
  }
  return 0;
}
