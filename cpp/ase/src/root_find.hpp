#pragma once
// Private helpers: bracketing scan and 1-D root refinement shared by the searches.
#include <cmath>
#include <functional>
#include <optional>
#include <utility>
#include <vector>

#include "ase/errors.hpp"
#include "ase/flutter.hpp"

namespace ase::detail {

// Counts evaluations of a scalar function and rejects non-finite values.
class CountedFunction {
public:
    explicit CountedFunction(std::function<double(double)> f) : f_(std::move(f)) {}
    double operator()(double x) { return counted(f_(x), x); }
    // Counts and checks a margin computed outside (with more than the margin at once).
    double counted(double v, double x) {
        ++count_;
        if (!std::isfinite(v))
            throw NumericalError("non-finite stability margin at " + std::to_string(x));
        return v;
    }
    int count() const { return count_; }

private:
    std::function<double(double)> f_;
    int count_ = 0;
};

// Root of f in [a, b] with f(a) f(b) <= 0, to |b - a| <= tol, by bisection or
// Brent's method (inverse quadratic interpolation safeguarded by bisection).
double refine_root(CountedFunction& f, double a, double b, double fa, double fb, double tol,
                   SearchAlgorithm algorithm, int max_iterations);

struct Bracket {
    // f(a), f(b) of opposite signs (>= 0 counts as unstable), a nearer the start
    double a, b, fa, fb;
};

// Scans f from x0 towards x_end on `points` equal intervals; returns the first
// sign change (leaving the sign of f0, whichever it is) and the number of sign changes
// seen (the scan stops at the first one unless count_all).
std::pair<std::optional<Bracket>, int> scan_first_crossing(CountedFunction& f, double x0,
                                                           double f0, double x_end, int points,
                                                           bool count_all);

// A margin with its first-order reach each way (AbscissaReach): how far x may move
// before, to first order, an eigenvalue reaches the imaginary axis.
struct ScanValue {
    double margin = 0, reach_up = 0, reach_down = 0;
};
using ScanEvaluator = std::function<ScanValue(double)>;

// scan_first_crossing with steps bounded by the reach: from each point the step is half
// the reach ahead, at least the uniform step |x_end - x0| / points and at most max_stride
// of them; a step longer than the uniform one is taken back (and shortened) unless half
// the reach back from its end covers it too, the second-order guard against a window
// between two points whose eigenvalues both look far from the axis.
std::pair<std::optional<Bracket>, int> adaptive_scan_first_crossing(
    CountedFunction& f, const ScanEvaluator& g, double x0, const ScanValue& v0, double x_end,
    int points, int max_stride, bool count_all);

// One sign change of f between neighbouring grid points, refined.
struct GridCrossing {
    double x;         // the refined root
    double f_before;  // f at the grid point on the start side of the root
};

// Every sign change of f along the grid xs (monotonic, either direction), each refined
// by refine_root to tol; the values of f at both ends are returned through f_first and
// f_last (xs needs at least two points).
std::vector<GridCrossing> grid_sign_changes(CountedFunction& f, const std::vector<double>& xs,
                                            double tol, SearchAlgorithm algorithm,
                                            int max_iterations, double& f_first, double& f_last);

// Both directions of a first-crossing search of margin(x) from x0 on [lo, hi]; from an
// unstable x0 only with o.boundary_when_unstable (else unstable_at_start, no crossings).
// `describe` turns a root into a Crossing; `refine` turns a scan's bracket into a root.
// With o.adaptive_scan and an evaluator `reach` (same margin, with its reach), the scans
// are adaptive_scan_first_crossing.
template <class Describe, class Refine>
SearchResult two_sided_search(CountedFunction& margin, double x0, double lo, double hi,
                              const SearchOptions& o, Describe describe, Refine refine,
                              const ScanEvaluator& reach = {}) {
    SearchResult r;
    r.lo = lo;
    r.hi = hi;
    const bool adaptive = o.adaptive_scan && reach;
    ScanValue v0;
    if (adaptive) {
        v0 = reach(x0);
        margin.counted(v0.margin, x0);
    }
    const double f0 = adaptive ? v0.margin : margin(x0);
    r.unstable_at_start = f0 >= 0;
    if (r.unstable_at_start && !o.boundary_when_unstable) {
        r.evaluations = margin.count();
        return r;
    }
    auto one_side = [&](double end, std::optional<Crossing>& out, int& changes) {
        if (end == x0) return;
        auto [bracket, n] =
            adaptive ? adaptive_scan_first_crossing(margin, reach, x0, v0, end, o.scan_points,
                                                    o.max_stride, o.count_crossings)
                     : scan_first_crossing(margin, x0, f0, end, o.scan_points, o.count_crossings);
        changes = n;
        if (!bracket) return;
        out = describe(refine(*bracket));
    };
    one_side(hi, r.upper, r.upper_crossings);
    one_side(lo, r.lower, r.lower_crossings);
    r.evaluations = margin.count();
    return r;
}

// The same with each bracket refined by refine_root (o.algorithm; Newton acts as Brent).
template <class Describe>
SearchResult two_sided_search(CountedFunction& margin, double x0, double lo, double hi,
                              const SearchOptions& o, Describe describe,
                              const ScanEvaluator& reach = {}) {
    return two_sided_search(margin, x0, lo, hi, o, describe, [&](const Bracket& b) {
        return refine_root(margin, b.a, b.b, b.fa, b.fb, o.tolerance, o.algorithm,
                           o.max_iterations);
    }, reach);
}

}  // namespace ase::detail
