# Warnings and sanitizers as INTERFACE targets, linked PRIVATE by every project target.
add_library(sanrl_warnings INTERFACE)
target_compile_options(sanrl_warnings INTERFACE
  -Wall -Wextra -Wshadow -Wconversion -Wsign-conversion -Wpedantic
  -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Woverloaded-virtual
  -Wdouble-promotion -Wformat=2 -Wimplicit-fallthrough)
if(SANRL_WARNINGS_AS_ERRORS)
  target_compile_options(sanrl_warnings INTERFACE -Werror)
endif()

add_library(sanrl_sanitizers INTERFACE)
if(SANRL_SANITIZE)
  target_compile_options(sanrl_sanitizers INTERFACE
    -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(sanrl_sanitizers INTERFACE -fsanitize=address,undefined)
endif()

# ThreadSanitizer (the tsan preset): the tests where threads meet, labelled concurrency. It
# cannot be combined with ASan, hence its own option and preset.
option(SANRL_TSAN "Build with ThreadSanitizer" OFF)
if(SANRL_TSAN)
  if(SANRL_SANITIZE)
    message(FATAL_ERROR "SANRL_TSAN and SANRL_SANITIZE cannot be combined")
  endif()
  # -Wno-tsan: GCC warns that TSan does not model atomic_thread_fence, which Boost.Asio's
  # std_fenced_block uses around handlers it runs inline. A fence TSan cannot see can only
  # make it report a race that is not one (it never hides one), and every such report would
  # still be read and explained here, so the warning is not an error of ours to fix.
  target_compile_options(sanrl_sanitizers INTERFACE -fsanitize=thread -fno-omit-frame-pointer -Wno-tsan)
  target_link_options(sanrl_sanitizers INTERFACE -fsanitize=thread)
endif()

add_library(sanrl_options INTERFACE)
target_link_libraries(sanrl_options INTERFACE sanrl_warnings sanrl_sanitizers)
# Includes start at the project root: #include "agent/network.hpp".
target_include_directories(sanrl_options INTERFACE ${PROJECT_SOURCE_DIR})

# What users of a project library need: the root include path (no warnings flags).
add_library(sanrl_options_public INTERFACE)
target_include_directories(sanrl_options_public INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(sanrl_options_public INTERFACE sanrl_sanitizers)

# libFuzzer (fuzz/, the `fuzz` preset; clang only): the project's code is instrumented for
# coverage and checked by ASan and UBSan; only the harnesses link libFuzzer's main
# (-fsanitize=fuzzer, fuzz/CMakeLists.txt).
option(SANRL_FUZZ "Build the libFuzzer harnesses (fuzz/; clang)" OFF)
if(SANRL_FUZZ)
  target_compile_options(sanrl_sanitizers INTERFACE
    -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(sanrl_sanitizers INTERFACE -fsanitize=address,undefined)
endif()
