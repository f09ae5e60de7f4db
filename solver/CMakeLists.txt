if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
find_package(OpenMP REQUIRED)
# Eigen (header only, Debian libeigen3-dev): the small dense problems of the Krylov solvers
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
option(FOSC_NATIVE "optimise fosc-solver for the build machine (-march=native)" ON)
# the wheel (scikit-build-core) needs no tests; a development build has them
if(DEFINED SKBUILD)
  set(FOSC_TESTS_DEFAULT OFF)
else()
  set(FOSC_TESTS_DEFAULT ON)
endif()
option(FOSC_TESTS "build the C++ unit tests (solver/tests, run by ctest)" ${FOSC_TESTS_DEFAULT})

# The solver core as a static library: fosc-solver and the unit tests link the same objects.
file(GLOB_RECURSE FOSC_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(REMOVE_ITEM FOSC_CORE_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/main.cpp)
add_library(fosc_core STATIC ${FOSC_CORE_SOURCES})
target_include_directories(fosc_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_features(fosc_core PUBLIC cxx_std_17)
target_compile_definitions(fosc_core PUBLIC FOSC_VERSION="${PROJECT_VERSION}")
# -fno-math-errno lets sqrt inline; no -ffast-math: results must not depend on reassociation
# and NaN checks must keep working.
set(FOSC_FLAGS -O3 -Wall -fno-math-errno -fno-trapping-math)
if(FOSC_NATIVE)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native FOSC_HAS_MARCH_NATIVE)
  if(FOSC_HAS_MARCH_NATIVE)
    list(APPEND FOSC_FLAGS -march=native)
  endif()
endif()
target_compile_options(fosc_core PUBLIC ${FOSC_FLAGS})
target_link_libraries(fosc_core PUBLIC OpenMP::OpenMP_CXX Eigen3::Eigen)
# Eigen solves only 60 x 60 problems here: its SIMD buys nothing, and with -march=native GCC 12
# warns falsely (maybe-uninitialized) in its AVX-512 reductions
target_compile_definitions(fosc_core PUBLIC EIGEN_DONT_VECTORIZE)

add_executable(fosc-solver ${CMAKE_CURRENT_SOURCE_DIR}/src/main.cpp)
target_link_libraries(fosc-solver PRIVATE fosc_core)
# the commit the binary was built from, for `fosc-solver --version` and so every history's
# solver_version (provenance): "+changes" when the solver sources differed from it, "unknown"
# outside a git checkout. Taken at configure time (pip install and `make test-cpp` configure
# each build); on main.cpp only, so a new commit recompiles one file.
set(FOSC_BUILD_COMMIT "unknown")
find_package(Git QUIET)
if(GIT_FOUND)
  execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --short=10 HEAD WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                  OUTPUT_VARIABLE _commit OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE _rc ERROR_QUIET)
  if(_rc EQUAL 0 AND _commit)
    set(FOSC_BUILD_COMMIT "${_commit}")
    execute_process(COMMAND ${GIT_EXECUTABLE} diff --quiet HEAD -- solver CMakeLists.txt pyproject.toml
                    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} RESULT_VARIABLE _dirty ERROR_QUIET)
    if(NOT _dirty EQUAL 0)
      set(FOSC_BUILD_COMMIT "${_commit}+changes")
    endif()
  endif()
endif()
target_compile_definitions(fosc-solver PRIVATE FOSC_BUILD_COMMIT="${FOSC_BUILD_COMMIT}")
if(DEFINED SKBUILD_PLATLIB_DIR)
  install(TARGETS fosc-solver RUNTIME DESTINATION fosc/_bin)
endif()

if(FOSC_TESTS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tests/CMakeLists.txt)
  add_subdirectory(tests)
endif()
