# Sanitizer builds apply to every target of the tree, so they are set once here.
if(PIVOTAL_ASAN AND PIVOTAL_TSAN)
  message(FATAL_ERROR "PIVOTAL_ASAN and PIVOTAL_TSAN cannot be combined")
endif()
if(PIVOTAL_ASAN)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(PIVOTAL_TSAN)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()
if(PIVOTAL_BUILD_FUZZERS)
  # Coverage instrumentation for every target; only the fuzz executables link
  # libFuzzer's main.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
