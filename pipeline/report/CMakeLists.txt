# report: the outcome of each stage, the comparison with the simulator's
# truth, the self-contained HTML accuracy report per subject and the study
# index, all from the stages' results in memory.
pivotal_add_stage(report
  SOURCES
    src/outcome.cpp
    src/truth_compare.cpp
    src/report_html.cpp
    src/headline.cpp
    src/report_svg.cpp
  PUBLIC pivotal::calibrate pivotal::digitize pivotal::register
)
