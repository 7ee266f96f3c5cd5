#include "source_options.h"

#include "pivotal/cal/names.h"

namespace pivotal::app {

void addSourceOptions(CLI::App& app, io::SourceSpec& spec, const std::string& positional_help) {
  app.add_option("source", spec.path, positional_help)->required();
  const std::vector<std::string> formats = io::sourceFormatNames();
  app.add_option_function<std::string>(
         "--format", [&spec](const std::string& name) { spec.format = *io::findSourceFormat(name); },
         cal::joinNames(formats, "|", "|"))
      ->check(CLI::IsMember(formats))
      ->default_str(io::toString(spec.format));
  app.add_option("--columns", spec.columns, "table layout, e.g. x,y,z,qx,qy,qz,qw or time,x,y,z,qw,qx,qy,qz,trigger");
  addUnitsOption(app, spec);
  addTableOptions(app, spec);
}

void addTableOptions(CLI::App& app, io::SourceSpec& spec) {
  app.add_option("--tools", spec.tools,
                 "table: tool groups of a row, KEY=NAME,... (a=Stylus,d=Reference): the prefix of --columns "
                 "(a:x), or without --columns the suffix of the header row's names (Xa, qoa)");
  app.add_option("--skip-lines", spec.skip_lines, "table: skip this many lines before looking for the data")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--rate", spec.rate_hz,
                 "table without a time column: frames per second (time = frame column or index / rate)")
      ->check(CLI::PositiveNumber);
  app.add_option("--missing", spec.missing,
                 "table: the value a not-seen tool's x,y,z all hold (e.g. 0, -9999, nan); all-zero and empty "
                 "groups are not seen in any case");
}

void addPivotOptions(CLI::App& app, cal::PivotOptions& options, std::string& method, const std::string& gates,
                     const std::vector<std::string>& extra_methods) {
  method = cal::toString(options.method);
  std::vector<std::string> names = cal::namesIn(cal::kPivotMethodNames);
  names.insert(names.end(), extra_methods.begin(), extra_methods.end());
  app.add_option("--method", method, cal::joinNames(names, "|", "|"))
      ->check(CLI::IsMember(names))
      ->capture_default_str();
  app.add_option("--max-rms-mm", options.max_rms_mm, gates + ": largest RMS residual")->capture_default_str();
  app.add_option("--min-coverage-deg", options.min_coverage_deg, gates + ": smallest rotation coverage")
      ->capture_default_str();
  app.add_option("--seed", options.seed, "seed of the robust method")->capture_default_str();
}

CLI::Option* addUnitsOption(CLI::App& app, io::SourceSpec& spec) {
  const std::string names = cal::joinNames(io::lengthUnitNames(), "|", "|");
  // Tables read their unit in any case ("CM" too), as they always have.
  const CLI::Validator known(
      [](std::string& name) -> std::string {
        return io::parseLengthUnit(CLI::detail::to_lower(name))
                   ? std::string()
                   : "unknown units '" + name + "' (" + cal::joinNames(io::lengthUnitNames(), ", ", " or ") + ")";
      },
      "");
  return app
      .add_option_function<std::string>(
          "--units",
          [&spec](const std::string& name) { spec.units = io::parseLengthUnit(CLI::detail::to_lower(name)); },
          "position units of a table: " + names + " (default mm; Polhemus layouts in)")
      ->check(known);
}

}  // namespace pivotal::app
