// fosc-solver CONFIG | --version | --bench N CONFIG [--threads T]
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <string>

#include <unistd.h>

#include "fosc.hpp"

static void usage() {
  std::fprintf(stderr,
               "usage: fosc-solver CONFIG\n"
               "       fosc-solver --version\n"
               "       fosc-solver --bench N CONFIG [--threads T]\n");
}

int main(int argc, char** argv) {
  // libgomp spins for a long time in barriers by default, which is ruinous when the cores are
  // shared with other processes. Its settings are read before main(), so re-execute once with a
  // short spin count unless the user chose a wait policy.
  if (!std::getenv("OMP_WAIT_POLICY") && !std::getenv("GOMP_SPINCOUNT") && !std::getenv("FOSC_REEXEC")) {
    setenv("GOMP_SPINCOUNT", "20000", 1);
    setenv("FOSC_REEXEC", "1", 1);
    execv("/proc/self/exe", argv);  // on failure just continue with the defaults
  }
  try {
    if (argc >= 2 && std::strcmp(argv[1], "--version") == 0) {
      std::printf("fosc-solver %s (commit %s)\n", FOSC_VERSION, FOSC_BUILD_COMMIT);
      return 0;
    }
    if (argc >= 2 && (std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0)) {
      usage();
      return 0;
    }
    if (argc >= 4 && std::strcmp(argv[1], "--bench") == 0) {
      int n = std::atoi(argv[2]);
      int threads = 0;
      if (argc >= 6 && std::strcmp(argv[4], "--threads") == 0) threads = std::atoi(argv[5]);
      if (n < 1) { usage(); return 2; }
      return run_bench(argv[3], n, threads);
    }
    if (argc != 2) {
      usage();
      return 2;
    }
    Config cfg = read_config(argv[1]);
    return run_solver(cfg);
  } catch (const FoscError& e) {
    std::fflush(stdout);
    std::fprintf(stderr, "error: %s\n", e.what());
    if (e.code == 3) std::printf("error: %s\n", e.what());
    std::fflush(stdout);
    return e.code;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "error: out of memory\n");
    return 4;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 4;
  }
}
