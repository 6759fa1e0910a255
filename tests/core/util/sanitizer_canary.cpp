// Proves that a sanitizer build really catches what it is for: run with
// "heap" it reads past a heap block (AddressSanitizer must stop it), with
// "ub" it overflows a signed integer (UBSan must stop it). Registered only
// when STUN_SANITIZE is on; ctest expects the sanitizer's report.
#include <cstdio>
#include <cstring>
#include <limits>
#include <vector>

int main(int argc, char** argv) {
  if (argc < 2) return 2;
  volatile int sink = 0;
  if (std::strcmp(argv[1], "heap") == 0) {
    std::vector<int> v(4, 1);
    int* p = v.data();
    volatile int index = 4;
    sink = p[index];  // one past the end
  } else if (std::strcmp(argv[1], "ub") == 0) {
    volatile int big = std::numeric_limits<int>::max();
    sink = big + 1;  // signed overflow
  } else {
    return 2;
  }
  std::printf("the sanitizer let it pass (%d)\n", int(sink));
  return 0;
}
