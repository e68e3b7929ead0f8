cmake_minimum_required(VERSION 3.18)
project(trajaug VERSION 0.3.4 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(TRAJAUG_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(TRAJAUG_BUILD_TESTS "Build the GoogleTest suites" ON)
option(TRAJAUG_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(TRAJAUG_WITH_TORCH "Build the LibTorch side (models/torch/, later train/)" ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

# Warnings as errors on our own code only; third-party headers come in as SYSTEM.
set(TRAJAUG_WARNINGS -Wall -Wextra -Wpedantic -Werror -Wno-unknown-pragmas)
if(TRAJAUG_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# Version string baked into the binary.
configure_file(motion/version.h.in ${CMAKE_BINARY_DIR}/generated/motion/version.h @ONLY)

# Skeleton profiles are embedded so the binary works from any directory.
file(GLOB TRAJAUG_PROFILES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/configs/profiles/*.yaml)
set(TRAJAUG_PROFILE_CPP ${CMAKE_BINARY_DIR}/generated/motion/embedded_profiles.cpp)
add_custom_command(
  OUTPUT ${TRAJAUG_PROFILE_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUT=${TRAJAUG_PROFILE_CPP} -DDIR=${CMAKE_SOURCE_DIR}/configs/profiles
          -P ${CMAKE_SOURCE_DIR}/cmake/embed_profiles.cmake
  DEPENDS ${TRAJAUG_PROFILES} ${CMAKE_SOURCE_DIR}/cmake/embed_profiles.cmake
  COMMENT "Embedding skeleton profiles")

function(trajaug_library name dir)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/${dir}/*.cpp)
  add_library(${name} STATIC ${srcs} ${ARGN})
  target_include_directories(${name} PUBLIC ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)
  target_compile_options(${name} PRIVATE ${TRAJAUG_WARNINGS})
endfunction()

trajaug_library(trajaug_motion motion ${TRAJAUG_PROFILE_CPP})
target_link_libraries(trajaug_motion PUBLIC Eigen3::Eigen yaml-cpp spdlog::spdlog Threads::Threads)
trajaug_library(trajaug_synth motion/synth)
target_link_libraries(trajaug_synth PUBLIC trajaug_motion)
# The run-time control kit: control inputs and their sources, the character
# simulation, springs, inertialization, root motion, features and their search.
trajaug_library(trajaug_control control)
target_link_libraries(trajaug_control PUBLIC trajaug_motion)
# The search's vector costs must round as its scalar oracle does: no fused multiply-add.
set_source_files_properties(${CMAKE_SOURCE_DIR}/control/feature_search.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
trajaug_library(trajaug_augment augment)
target_link_libraries(trajaug_augment PUBLIC trajaug_control trajaug_motion)
# Run-time network evaluation on Eigen (the LibTorch training side arrives with train/).
trajaug_library(trajaug_models models)
target_link_libraries(trajaug_models PUBLIC trajaug_control trajaug_motion)
if(TRAJAUG_WITH_TORCH)
  # Debian's libtorch-dev; its headers come in as SYSTEM (imported target).
  find_package(Torch REQUIRED)
  trajaug_library(trajaug_torch models/torch)
  target_link_libraries(trajaug_torch PUBLIC trajaug_models ${TORCH_LIBRARIES})
endif()
# Training: options, fused optimizers and checkpoints are LibTorch-free (and
# sanitizer-tested); the loops themselves are in train/torch/.
trajaug_library(trajaug_train train)
# The optimizer's sqrt must not set errno, or GCC cannot vectorise its pass.
set_source_files_properties(${CMAKE_SOURCE_DIR}/train/optimizer.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno")
target_link_libraries(trajaug_train PUBLIC trajaug_models trajaug_control trajaug_motion)
if(TRAJAUG_WITH_TORCH)
  trajaug_library(trajaug_train_torch train/torch)
  target_link_libraries(trajaug_train_torch PUBLIC trajaug_train trajaug_torch)
  # Data-parallel training (train/torch/distributed.cpp): c10d's ProcessGroupGloo
  # is declared only under USE_C10D_GLOO; Debian's libtorch_cpu exports it.
  target_compile_definitions(trajaug_train_torch PRIVATE USE_C10D_GLOO)
endif()
trajaug_library(trajaug_eval eval)
target_link_libraries(trajaug_eval PUBLIC trajaug_models trajaug_augment trajaug_control trajaug_motion)
# The report and its three.js player (report/): clips, the page, Table 1 as
# HTML. The player's page code is embedded; three.js is read at run time from
# $TRAJAUG_THREE_JS or this tree's third_party/node (scripts/setup.sh).
set(TRAJAUG_PLAYER_CPP ${CMAKE_BINARY_DIR}/generated/report/embedded_player.cpp)
add_custom_command(
  OUTPUT ${TRAJAUG_PLAYER_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUT=${TRAJAUG_PLAYER_CPP} -DDIR=${CMAKE_SOURCE_DIR}/report
          -P ${CMAKE_SOURCE_DIR}/cmake/embed_report.cmake
  DEPENDS ${CMAKE_SOURCE_DIR}/report/player.js ${CMAKE_SOURCE_DIR}/report/player.css
          ${CMAKE_SOURCE_DIR}/cmake/embed_report.cmake
  COMMENT "Embedding the report player")
find_package(ZLIB REQUIRED)
trajaug_library(trajaug_report report ${TRAJAUG_PLAYER_CPP})
target_link_libraries(trajaug_report PUBLIC trajaug_eval ZLIB::ZLIB)
target_compile_definitions(trajaug_report PRIVATE
  TRAJAUG_THREE_CJS="${CMAKE_SOURCE_DIR}/third_party/node/node_modules/three/build/three.cjs")
# One function per subcommand (commands/commands.h); those that train are in
# commands/torch/, or refuse from commands/without_torch/ in a build
# without LibTorch: the one place that knows.
if(TRAJAUG_WITH_TORCH)
  file(GLOB TRAJAUG_COMMAND_TORCH_SRCS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/commands/torch/*.cpp)
  set(TRAJAUG_COMMAND_EXTRA ${TRAJAUG_COMMAND_TORCH_SRCS})
else()
  set(TRAJAUG_COMMAND_EXTRA ${CMAKE_SOURCE_DIR}/commands/without_torch/refusals.cpp)
endif()
trajaug_library(trajaug_commands commands ${TRAJAUG_COMMAND_EXTRA})
target_link_libraries(trajaug_commands PUBLIC trajaug_eval trajaug_train trajaug_augment trajaug_synth trajaug_motion)
if(TRAJAUG_WITH_TORCH)
  target_link_libraries(trajaug_commands PUBLIC trajaug_train_torch)
endif()
target_link_libraries(trajaug_commands PUBLIC trajaug_report)
# Where `trajaug reproduce` finds its figure script (overridable with --figure-script).
target_compile_definitions(trajaug_commands PRIVATE TRAJAUG_SCRIPTS_DIR="${CMAKE_SOURCE_DIR}/scripts")

add_executable(trajaug cli/main.cpp)
file(GLOB TRAJAUG_CLI_SRCS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/cli/*.cpp)
list(REMOVE_ITEM TRAJAUG_CLI_SRCS ${CMAKE_SOURCE_DIR}/cli/main.cpp)
add_library(trajaug_cli STATIC ${TRAJAUG_CLI_SRCS})
target_link_libraries(trajaug_cli PUBLIC trajaug_commands CLI11::CLI11)
target_compile_options(trajaug_cli PRIVATE ${TRAJAUG_WARNINGS})
target_link_libraries(trajaug PRIVATE trajaug_cli)
target_compile_options(trajaug PRIVATE ${TRAJAUG_WARNINGS})

if(TRAJAUG_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  function(trajaug_test name dir)
    file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/${dir}/*.cpp)
    add_executable(${name} ${srcs})
    target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main)
    target_compile_options(${name} PRIVATE ${TRAJAUG_WARNINGS})
    target_compile_definitions(${name} PRIVATE
      TRAJAUG_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
      TRAJAUG_SHARED_DIR="${CMAKE_SOURCE_DIR}/../shared")
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
  endfunction()
  trajaug_test(test_motion motion trajaug_motion)
  trajaug_test(test_control control trajaug_control)
  trajaug_test(test_synth synth trajaug_synth)
  trajaug_test(test_augment augment trajaug_eval trajaug_augment trajaug_synth)
  trajaug_test(test_eval eval trajaug_eval trajaug_synth)
  trajaug_test(test_models models trajaug_models trajaug_synth)
  trajaug_test(test_train train trajaug_train)
  if(TRAJAUG_WITH_TORCH)
    trajaug_test(test_torch torch trajaug_train_torch trajaug_synth)
    # The fused LMM training step against its autograd oracle (tests/train/torch/).
    trajaug_test(test_train_torch train/torch trajaug_train_torch)
  endif()
  trajaug_test(test_report report trajaug_report trajaug_synth)
  # The player in a real browser (headless Chromium + puppeteer-core): exits 77
  # (skipped) when chromium, node or third_party/node is missing.
  add_test(NAME report_browser COMMAND bash ${CMAKE_SOURCE_DIR}/tests/report/browser_test.sh $<TARGET_FILE:trajaug>
           ${CMAKE_BINARY_DIR}/report_browser)
  set_tests_properties(report_browser PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
  trajaug_test(test_commands commands trajaug_commands)
  trajaug_test(test_cli cli trajaug_cli)
  add_dependencies(test_cli trajaug)
  target_compile_definitions(test_cli PRIVATE TRAJAUG_BINARY="$<TARGET_FILE:trajaug>")
  if(TRAJAUG_WITH_TORCH)
    target_compile_definitions(test_cli PRIVATE TRAJAUG_HAVE_TORCH=1)
    # The reproduction chain through a real single-node Slurm (munged, slurmctld,
    # slurmd on localhost; tests/slurm/run_slurm_test.sh): exits 77 (skipped)
    # only when the cluster cannot be started (not root, slurm-wlm or munge
    # missing, a daemon that does not come up).
    add_test(NAME slurm_chain COMMAND bash ${CMAKE_SOURCE_DIR}/tests/slurm/run_slurm_test.sh $<TARGET_FILE:trajaug>
             ${CMAKE_SOURCE_DIR})
    set_tests_properties(slurm_chain PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
  endif()
endif()

if(TRAJAUG_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  file(GLOB TRAJAUG_BENCH_SRCS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/bench/*.cpp)
  foreach(src ${TRAJAUG_BENCH_SRCS})
    get_filename_component(bname ${src} NAME_WE)
    if(bname STREQUAL "bench_train")
      if(NOT TRAJAUG_WITH_TORCH)
        continue()
      endif()
      add_executable(${bname} ${src})
      target_link_libraries(${bname} PRIVATE trajaug_train_torch benchmark::benchmark)
      target_compile_options(${bname} PRIVATE ${TRAJAUG_WARNINGS})
      continue()
    endif()
    add_executable(${bname} ${src})
    target_link_libraries(${bname} PRIVATE trajaug_eval trajaug_models trajaug_augment trajaug_synth trajaug_motion benchmark::benchmark)
    target_compile_definitions(${bname} PRIVATE TRAJAUG_BENCH_SHARED_DIR="${CMAKE_SOURCE_DIR}/../shared")
    target_compile_options(${bname} PRIVATE ${TRAJAUG_WARNINGS})
  endforeach()
endif()
