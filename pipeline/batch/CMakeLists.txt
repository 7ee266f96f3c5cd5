# batch: the study config of `pivotal run` / `pivotal validate` and the
# runner that takes every subject through the stages, in parallel (oneTBB).
pivotal_add_stage(batch
  SOURCES
    src/config_fields.cpp
    src/run_config.cpp
    src/batch_run.cpp
  PUBLIC pivotal::calibrate pivotal::digitize pivotal::register pivotal::report
  PRIVATE TBB::tbb
)
