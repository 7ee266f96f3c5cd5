#include "source_options.h"

namespace pivotal::app {

void addSourceOptions(CLI::App& app, io::SourceSpec& spec, const std::string& positional_help) {
  app.add_option("source", spec.path, positional_help)->required();
  app.add_option("--format", spec.format, "auto|plus|nrrd|ndi|table|matrix")
      ->check(CLI::IsMember({"auto", "plus", "nrrd", "ndi", "table", "matrix"}))
      ->capture_default_str();
  app.add_option("--columns", spec.columns, "table layout, e.g. x,y,z,qx,qy,qz,qw or time,x,y,z,qw,qx,qy,qz,trigger");
  app.add_option("--units", spec.units, "position units of a table: mm|cm|m|in (default mm; Polhemus layouts in)");
}

}  // namespace pivotal::app
