// Writes the tiny-city fixture run (city_run.h: raw-pixel baselines with
// made-up variances) to a run file, e.g. for the docs' `stun gui
// --screenshot` pictures until trained models exist.
//
//   make_city_run_file CITY_DIR OUT.h5   (renders the tiny city into CITY_DIR when missing)

#include <cstdio>
#include <exception>

#include "core/io/run_file.h"
#include "tests/ui/city_run.h"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: make_city_run_file CITY_DIR OUT.h5\n");
    return 2;
  }
  try {
    stun::write_run_file(argv[2], stun::testing::make_city_run(argv[1]));
    std::printf("wrote %s\n", argv[2]);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "make_city_run_file: %s\n", e.what());
    return 1;
  }
}
