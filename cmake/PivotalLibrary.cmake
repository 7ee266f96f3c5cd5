# The soname and the exported name (pivotal::NAME in the installed package,
# as the alias spells it in the tree) of one of pivotal's libraries. Before
# 1.0 the soname carries the minor version: 0.1 and 0.2 are not compatible.
function(pivotal_library_properties target export_name)
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${export_name}
    VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
endfunction()
