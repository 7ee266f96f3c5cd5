#pragma once
// The recording formats by name: one table (in open_source.cpp) holds, per
// format, its name, what it is, how it opens and what `auto` detection knows
// of it. The source factory (openSource), the config's `format` key and the
// CLI's --format (help and allowed values) all read it.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace pivotal::io {

enum class SourceFormat {
  kAuto,    ///< tell by the path: a folder, the extension, the first lines
  kPlus,    ///< PLUS sequence metafile (.igs.mha, .seq.mha, .mhd)
  kNrrd,    ///< PLUS sequence NRRD (.seq.nrrd)
  kNdi,     ///< NDI Track CSV export
  kTable,   ///< a pose table with a declared column layout (--columns)
  kMatrix,  ///< 4x4 matrix text, or a folder of one matrix per file
};

/// A format as the CLI and the config know it.
struct SourceFormatName {
  SourceFormat value;
  const char* name;         ///< as --format and the config spell it
  const char* description;  ///< what it reads, in words
};

/// `auto`, then every format of the table, in its order.
const std::vector<SourceFormatName>& sourceFormats();
/// The names, in the same order: "auto", "plus", "nrrd", "ndi", "table", "matrix".
std::vector<std::string> sourceFormatNames();

const char* toString(SourceFormat format);
/// The format named exactly `name`; nullopt for any other name.
std::optional<SourceFormat> findSourceFormat(std::string_view name);
/// The format a user typed for the source at `where`, in any case (empty:
/// auto; "igtl" for a live igtl:// address: auto). Throws InputError naming
/// `where`: "unknown format 'mp4' (auto, plus, nrrd, ndi, table or matrix)".
SourceFormat parseSourceFormat(const std::string& name, const std::string& where);
/// Whether a source of this format may be a folder (auto and matrix).
bool readsFolders(SourceFormat format);

}  // namespace pivotal::io
