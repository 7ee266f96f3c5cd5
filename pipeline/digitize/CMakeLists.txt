# digitize: tip points g = x + R p in the reference frame (on calibrate's
# tip_stream), the landmark and sweep capture on them, and their outputs.
pivotal_add_stage(digitize
  SOURCES
    src/landmarks.cpp
    src/landmark_stats.cpp
    src/sweep.cpp
    src/digitize_run.cpp
    src/digitize_output.cpp
  PUBLIC pivotal::calibrate
)
