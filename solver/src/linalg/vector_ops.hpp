// Element-wise vector kernels of the Krylov solvers (gmres.hpp, gmres_dr.hpp): threaded above
// 50,000 entries, each entry computed alone, so the results do not depend on the thread count.
#pragma once

namespace fosc::linalg {

// b = a
inline void copy(long N, const double* a, double* b) {
#pragma omp parallel for schedule(static) if (N > 50000)
  for (long i = 0; i < N; ++i) b[i] = a[i];
}
// y = alpha a + beta y (alpha = 0: a is not read)
inline void axpby(long N, double alpha, const double* a, double beta, double* y) {
#pragma omp parallel for schedule(static) if (N > 50000)
  for (long i = 0; i < N; ++i) y[i] = (alpha != 0.0 ? alpha * a[i] : 0.0) + beta * y[i];
}
// y *= a
inline void scale(long N, double a, double* y) {
#pragma omp parallel for schedule(static) if (N > 50000)
  for (long i = 0; i < N; ++i) y[i] *= a;
}
// y += a x
inline void axpy(long N, double a, const double* x, double* y) {
#pragma omp parallel for schedule(static) if (N > 50000)
  for (long i = 0; i < N; ++i) y[i] += a * x[i];
}

}  // namespace fosc::linalg
