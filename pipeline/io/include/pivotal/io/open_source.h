#pragma once
// Opening a recording by format name or by looking at it.

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pivotal/io/frame_source.h"
#include "pivotal/io/source_format.h"
#include "pivotal/io/units.h"

namespace pivotal::io {

/// What the user said about a source on the command line or in a config.
struct SourceSpec {
  std::string path;  ///< file or folder
  SourceFormat format = SourceFormat::kAuto;
  std::string columns;  ///< table layout, e.g. "x,y,z,qx,qy,qz,qw" (table only)
  /// The unit of a table's positions; nullopt: the layout's default (mm, in for Polhemus layouts).
  std::optional<LengthUnit> units;
  std::string tool_name = "Tool";  ///< name given to the single tool of a table or matrix source
  // Tables only; the meaning of each field is that of io::TableOptions (table_reader.h).
  std::string tools;     ///< tool groups of a row, e.g. "a=Stylus,d=Reference"
  int skip_lines = 0;    ///< lines skipped before the table is looked at
  double rate_hz = 0.0;  ///< [Hz] frame rate of a table without a time column; 0: none
  std::string missing;   ///< the value a not-seen tool's position fields hold, e.g. "0" or "nan"

  // Live sources only (path igtl://HOST[:PORT], default port 18944); the
  // meaning of each field is that of io::IgtlOptions (igtl_source.h).
  std::vector<std::string> live_tools;  ///< tools to carry: the primary tool first, then e.g. the reference
  double max_skew_ms = 50.0;            ///< [ms] partner poses further from the primary's time are stale; 0: no limit
  std::int64_t max_frames = 0;          ///< stop after this many frames; 0: no limit
  double duration_s = 0.0;              ///< [s] stop after this long; 0: no limit
  double idle_timeout_s = 0.0;          ///< [s] stop after this long without a message; 0: wait
  double connect_timeout_s = 10.0;      ///< [s] keep retrying a server that is not up yet
  double reconnect_timeout_s = 30.0;    ///< [s] after losing the server, give up after this long
  const std::atomic<bool>* stop = nullptr;  ///< set (e.g. by a SIGINT handler) to end the stream cleanly
  std::function<void()> on_wait;            ///< called while a live source waits for a message (IgtlOptions::on_wait)
};

/// Opens the source in its format (the table of source_format.h; `auto`
/// tells it from the path). `picked`, when given, receives a one-line note of
/// what was chosen and why ("PLUS sequence metafile (extension .mha)").
/// Throws InputError when the path is missing or the format cannot be told.
std::unique_ptr<FrameSource> openSource(const SourceSpec& spec, std::string* picked = nullptr);

}  // namespace pivotal::io
