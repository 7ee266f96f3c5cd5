#pragma once
// Reading NDI Track CSV exports (FORMATS.md, "NDI Track CSV export").

#include <memory>
#include <string>
#include <vector>

#include "pivotal/io/frame_source.h"

namespace pivotal::io {

/// The pose name pivotal gives the tool of an NDI port label:
/// `Port 0x01: JJH Probe  s/n:3E4C880C` gives `JJHProbeToTracker` (the tool
/// name, letters and digits only); a label without a name (`Port 1`, older
/// exports) gives `Port01ToTracker` (the port number, two digits at least).
std::string ndiPoseName(const std::string& port_label);

/// Streams an NDI Track CSV export, one frame per row. The header line
/// (`Tools,Port ...,Frame,Time [sec],Face,State,Q0,...`) gives the columns of
/// a tool group; each row holds a tool count, then per tool a group that
/// starts with its port label and ends with its markers (`Markers` = count,
/// then State,Tx,Ty,Tz per marker). Tools are the ports of the first row; a
/// port absent from a later row is kMissing there, a port new in a later row
/// is ignored with a warning. Quaternions are scalar first (Q0 = w),
/// translations mm. A State other than OK (`Missing`, `Too Few Markers`, ...,
/// with sentinel values such as -3.697314E28) gives kInvalid. Timestamps are
/// the `Time [sec]` column (Unix epoch seconds); older exports without it use
/// the NDI frame number as time (describe() says so).
class NdiCsvReader final : public FrameSource {
 public:
  /// Opens the file and reads the header and the first row to learn the
  /// tools. Throws InputError naming file and line for unreadable input.
  explicit NdiCsvReader(const std::string& path);
  ~NdiCsvReader() override;

  [[nodiscard]] const std::vector<std::string>& tools() const override;
  bool next(Frame& frame) override;
  [[nodiscard]] std::vector<std::string> warnings() const override;
  [[nodiscard]] std::string describe() const override;
  /// The port of the tool: `Port01`, `Port 0x01`, `0x01`, `1` for port 0x01.
  [[nodiscard]] std::vector<std::string> toolAliases(std::size_t index) const override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pivotal::io
