// Seed writer for the fuzz suite (tests/fuzz/fuzz.py), not part of the product:
//   fuzz_mat73 IN.mat OUT.mat    rewrites a structure file as MATLAB v7.3 with
//                                the project's own writer
//   fuzz_mat73 --png IN OUT.png  re-encodes an image as PNG with OpenCV
#include <opencv2/imgcodecs.hpp>

#include <cstdio>
#include <cstring>
#include <exception>

#include "core/io/structure_file.h"

int main(int argc, char** argv) {
  try {
    if (argc == 4 && std::strcmp(argv[1], "--png") == 0) {
      const cv::Mat img = cv::imread(argv[2], cv::IMREAD_COLOR);
      if (img.empty() || !cv::imwrite(argv[3], img)) {
        std::fprintf(stderr, "fuzz_mat73: cannot convert %s to %s\n", argv[2], argv[3]);
        return 1;
      }
      return 0;
    }
    if (argc != 3) {
      std::fprintf(stderr, "usage: fuzz_mat73 IN.mat OUT.mat | fuzz_mat73 --png IN OUT.png\n");
      return 1;
    }
    const stun::PlaceDataset d = stun::read_structure_file(argv[1]);
    stun::write_structure_file(argv[2], d, stun::MatVersion::V73);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_mat73: %s\n", e.what());
    return 1;
  }
}
