# report: the outcome of each stage, the self-contained HTML accuracy report
# per subject and the study index.
pivotal_add_stage(report
  SOURCES
    src/outcome.cpp
    src/report_html.cpp
    src/report_svg.cpp
  PRIVATE pivotal::io
)
