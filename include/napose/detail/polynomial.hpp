// napose/detail/polynomial.hpp: real roots of polynomials of low degree on the monotonic pieces,
// by bisection (the camera models' inverse and valid range, camera.hpp) or by Newton's method
// kept inside the bracket (the P4Pf resultant, solvers/p4pf.hpp). Private.
#pragma once

#include <cmath>
#include <limits>

namespace napose {
namespace detail {

constexpr int kMaxPolynomialDegree = 8;

// p[0] + p[1] x + ... + p[degree] x^degree.
inline double polynomial(const double* p, int degree, double x) {
  double y = p[degree];
  for (int i = degree - 1; i >= 0; --i) y = y * x + p[i];
  return y;
}

// A root of p in [a, b], where p(a) = pa and p(b) have opposite signs, by bisection to the last
// bit.
inline double bisect_root(const double* p, int degree, double a, double b, double pa) {
  for (int i = 0; i < 2100; ++i) {
    const double mid = 0.5 * (a + b);
    if (!(mid > a && mid < b)) break;
    const double pm = polynomial(p, degree, mid);
    if (pm == 0.0) return mid;
    if ((pm < 0.0) == (pa < 0.0)) {
      a = mid;
      pa = pm;
    } else {
      b = mid;
    }
  }
  return 0.5 * (a + b);
}

// A root of p in [a, b], where p is monotonic and p(a) = pa and p(b) have opposite signs, by
// Newton's method from the midpoint: each step shrinks the bracket by the sign of p, and a step
// that would leave it is replaced by a bisection. Ends when a step moves x by at most 1e-15 |x|.
inline double newton_root(const double* p, int degree, double a, double b, double pa) {
  double x = 0.5 * (a + b);
  for (int i = 0; i < 200; ++i) {
    double y = p[degree], dy = 0.0;
    for (int k = degree - 1; k >= 0; --k) {
      dy = dy * x + y;
      y = y * x + p[k];
    }
    if (y == 0.0) return x;
    if ((y < 0.0) == (pa < 0.0)) {
      a = x;
    } else {
      b = x;
    }
    double next = x - y / dy;
    if (!(next > a && next < b)) next = 0.5 * (a + b);
    if (!(next > a && next < b) || std::fabs(next - x) <= 1e-15 * std::fabs(x)) return next;
    x = next;
  }
  return x;
}

// How real_roots() refines each root: bisection to the last bit, or newton_root().
enum class RootRefinement { kBisection, kNewton };

// The real roots of p (degree <= kMaxPolynomialDegree) in [lo, hi], ascending, written to roots
// (room for kMaxPolynomialDegree); returns how many. p is monotonic between the roots of p', found
// the same way, so each such piece holds at most one root, found by bisection. A root of even
// multiplicity counts only where p is exactly 0 at it.
inline int real_roots(const double* p, int degree, double lo, double hi, double* roots,
                      RootRefinement refinement = RootRefinement::kBisection) {
  while (degree > 0 && p[degree] == 0.0) --degree;
  if (degree == 0) return 0;
  if (degree == 1) {
    const double x = -p[0] / p[1];
    if (!(x >= lo && x <= hi)) return 0;
    roots[0] = x;
    return 1;
  }
  double derivative[kMaxPolynomialDegree] = {};
  for (int i = 0; i < degree; ++i) derivative[i] = (i + 1) * p[i + 1];
  double critical[kMaxPolynomialDegree] = {};
  const int num_critical = real_roots(derivative, degree - 1, lo, hi, critical, refinement);

  int count = 0;
  const auto add = [&](double x) {
    if (count == 0 || x > roots[count - 1]) roots[count++] = x;
  };
  double a = lo;
  double pa = polynomial(p, degree, lo);
  for (int j = 0; j <= num_critical; ++j) {
    const double b = j < num_critical ? critical[j] : hi;
    const double pb = polynomial(p, degree, b);
    if (pa == 0.0) {
      add(a);
    } else if (pb != 0.0 && (pa < 0.0) != (pb < 0.0)) {
      add(refinement == RootRefinement::kNewton ? newton_root(p, degree, a, b, pa)
                                                : bisect_root(p, degree, a, b, pa));
    }
    a = b;
    pa = pb;
  }
  if (pa == 0.0) add(a);
  return count;
}

// The smallest positive root of p, which has p(0) = 1 > 0 (+inf if none), searched up to Cauchy's
// bound on the roots' magnitude (or up to hi, if smaller).
inline double first_positive_root(const double* p, int degree, double hi) {
  while (degree > 0 && p[degree] == 0.0) --degree;
  if (degree == 0) return std::numeric_limits<double>::infinity();
  double bound = 0.0;
  for (int i = 0; i < degree; ++i) bound = std::fmax(bound, std::fabs(p[i] / p[degree]));
  hi = std::fmin(hi, 1.0 + bound);
  double roots[kMaxPolynomialDegree];
  const int count = real_roots(p, degree, 0.0, hi, roots);
  return count > 0 ? roots[0] : std::numeric_limits<double>::infinity();
}

}  // namespace detail
}  // namespace napose
