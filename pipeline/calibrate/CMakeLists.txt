# calibrate: a recording (or a live stream) of pivot poses through libcal's
# solvers into the tool file, the PLUS XML and the calibration report; the
# pairing of the pointer with the reference in time (tip_stream), which
# digitizing uses too.
pivotal_add_stage(calibrate
  SOURCES
    src/calibration.cpp
    src/calibration_output.cpp
    src/live_calibration.cpp
    src/tool_check.cpp
    src/tip_stream.cpp
  PUBLIC pivotal::io
  PRIVATE pugixml::pugixml Boost::headers
)
