# simulate: synthetic sessions and phantom meshes with known ground truth,
# for `pivotal simulate`, the demo data, the tests and the benchmarks.
pivotal_add_stage(simulate
  SOURCES
    src/simulate_mesh.cpp
    src/simulate_session.cpp
    src/simulate_output.cpp
  PUBLIC pivotal::io
)
