# calibrate: a recording (or a live stream) of pivot poses through libcal's
# solvers into the tool file, the PLUS XML and the calibration report.
pivotal_add_stage(calibrate
  SOURCES
    src/calibration.cpp
    src/calibration_output.cpp
    src/live_calibration.cpp
    src/tool_check.cpp
  PUBLIC pivotal::io
  PRIVATE pugixml::pugixml Boost::headers
)
