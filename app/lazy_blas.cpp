// `stun` (the light binary) does not load the BLAS at start: this
// cblas_sgemm loads libblas.so.3 on the first call. OpenBLAS reserves
// 128 MiB per thread in its load-time constructor and, under an
// address-space limit (ulimit -v) too small for that, retries forever
// before main() could say anything. Loaded here, after main() has fitted
// its thread count to the limit (app/address_limit.h), it starts. stun-full
// links the BLAS as usual (LibTorch needs it at start); `stun` checks the
// limit before it hands a command over.

#include <cblas.h>
#include <dlfcn.h>

#include <string>

#include "core/util/error.h"

namespace {

using Sgemm = void (*)(CBLAS_LAYOUT, CBLAS_TRANSPOSE, CBLAS_TRANSPOSE, CBLAS_INT, CBLAS_INT,
                       CBLAS_INT, float, const float*, CBLAS_INT, const float*, CBLAS_INT, float,
                       float*, CBLAS_INT);

Sgemm load_sgemm() {
  void* blas = dlopen("libblas.so.3", RTLD_NOW | RTLD_GLOBAL);
  if (!blas) {
    const char* why = dlerror();
    throw stun::StunError(std::string("cannot load the BLAS (libblas.so.3): ") +
                          (why ? why : "unknown error"));
  }
  auto* fn = reinterpret_cast<Sgemm>(dlsym(blas, "cblas_sgemm"));
  if (!fn) throw stun::StunError("the BLAS (libblas.so.3) has no cblas_sgemm");
  return fn;
}

}  // namespace

extern "C" void cblas_sgemm(CBLAS_LAYOUT layout, CBLAS_TRANSPOSE trans_a, CBLAS_TRANSPOSE trans_b,
                            const CBLAS_INT m, const CBLAS_INT n, const CBLAS_INT k,
                            const float alpha, const float* a, const CBLAS_INT lda, const float* b,
                            const CBLAS_INT ldb, const float beta, float* c, const CBLAS_INT ldc) {
  static const Sgemm sgemm = load_sgemm();  // thread-safe, once
  sgemm(layout, trans_a, trans_b, m, n, k, alpha, a, lda, b, ldb, beta, c, ldc);
}
