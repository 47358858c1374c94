#include "root_find.hpp"

#include <algorithm>
#include <limits>

namespace ase::detail {

double refine_root(CountedFunction& f, double a, double b, double fa, double fb, double tol,
                   SearchAlgorithm algorithm, int max_iterations) {
    if (fa == 0.0) return a;
    if (fb == 0.0) return b;
    if (algorithm == SearchAlgorithm::Bisection) {
        for (int it = 0; it < max_iterations && std::abs(b - a) > tol; ++it) {
            const double m = 0.5 * (a + b);
            const double fm = f(m);
            if ((fm < 0) == (fa < 0)) { a = m; fa = fm; } else { b = m; fb = fm; }
        }
        return 0.5 * (a + b);
    }
    // Brent (1973), in the form of Numerical Recipes' zbrent.
    double c = b, fc = fb, d = b - a, e = d;
    for (int it = 0; it < max_iterations; ++it) {
        if ((fb > 0) == (fc > 0)) { c = a; fc = fa; d = e = b - a; }
        if (std::abs(fc) < std::abs(fb)) { a = b; b = c; c = a; fa = fb; fb = fc; fc = fa; }
        // The 2 eps |b| term (as in zbrent) makes a tolerance finer than the float spacing
        // at the root end at machine precision instead of cycling to max_iterations.
        const double tol1 = 2.0 * std::numeric_limits<double>::epsilon() * std::abs(b) + 0.5 * tol,
                     xm = 0.5 * (c - b);
        if (std::abs(xm) <= tol1 || fb == 0.0) return b;
        if (std::abs(e) >= tol1 && std::abs(fa) > std::abs(fb)) {
            double p, q, r;
            const double s = fb / fa;
            if (a == c) {
                p = 2.0 * xm * s;
                q = 1.0 - s;
            } else {
                q = fa / fc;
                r = fb / fc;
                p = s * (2.0 * xm * q * (q - r) - (b - a) * (r - 1.0));
                q = (q - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if (p > 0) q = -q;
            p = std::abs(p);
            if (2.0 * p < std::min(3.0 * xm * q - std::abs(tol1 * q), std::abs(e * q))) {
                e = d;
                d = p / q;
            } else {
                d = xm;
                e = d;
            }
        } else {
            d = xm;
            e = d;
        }
        a = b;
        fa = fb;
        b += std::abs(d) > tol1 ? d : (xm > 0 ? tol1 : -tol1);
        fb = f(b);
    }
    throw NumericalError("root refinement did not converge in " + std::to_string(max_iterations) +
                         " iterations");
}

std::pair<std::optional<Bracket>, int> scan_first_crossing(CountedFunction& f, double x0,
                                                           double f0, double x_end, int points,
                                                           bool count_all) {
    std::optional<Bracket> first;
    int changes = 0;
    double xp = x0, fp = f0;
    for (int i = 1; i <= points; ++i) {
        const double x = x0 + (x_end - x0) * i / points;
        const double fx = f(x);
        if ((fx >= 0) != (fp >= 0)) {
            ++changes;
            if (!first) first = Bracket{xp, x, fp, fx};
            if (first && !count_all) break;
        }
        xp = x;
        fp = fx;
    }
    return {first, changes};
}

std::pair<std::optional<Bracket>, int> adaptive_scan_first_crossing(
    CountedFunction& f, const ScanEvaluator& g, double x0, const ScanValue& v0, double x_end,
    int points, int max_stride, bool count_all) {
    constexpr double kSafety = 0.5;  // step = this fraction of the first-order reach
    std::optional<Bracket> first;
    int changes = 0;
    const double s = x_end >= x0 ? 1.0 : -1.0;
    const double h_min = std::abs(x_end - x0) / points, h_max = max_stride * h_min;
    double x = x0, h_cap = h_max;
    ScanValue cur = v0;
    while (s * (x_end - x) > 0) {
        const double ahead = s > 0 ? cur.reach_up : cur.reach_down;
        // Inside an unstable stretch (counting on) the reach means nothing: uniform steps.
        const double h =
            cur.margin >= 0 ? h_min : std::max(h_min, std::min(kSafety * ahead, h_cap));
        // The last step lands on x_end (no sliver of a step before it).
        const bool last = s * (x_end - x) <= h * (1 + 1e-9);
        const double xn = last ? x_end : x + s * h;
        ScanValue next = g(xn);
        f.counted(next.margin, xn);
        const bool change = (next.margin >= 0) != (cur.margin >= 0);
        const double step = std::abs(xn - x);
        if (!change && step > h_min * (1 + 1e-9)) {
            const double back = s > 0 ? next.reach_down : next.reach_up;
            if (kSafety * back < step) {  // the far end does not vouch for the step
                h_cap = std::max(h_min, std::min(kSafety * back, 0.5 * step));
                continue;
            }
        }
        h_cap = h_max;
        if (change) {
            ++changes;
            if (!first) first = Bracket{x, xn, cur.margin, next.margin};
            if (first && !count_all) break;
        }
        x = xn;
        cur = next;
    }
    return {first, changes};
}

std::vector<GridCrossing> grid_sign_changes(CountedFunction& f, const std::vector<double>& xs,
                                            double tol, SearchAlgorithm algorithm,
                                            int max_iterations, double& f_first, double& f_last) {
    if (xs.size() < 2) throw InvalidInput("sign-change search needs at least two grid points");
    std::vector<GridCrossing> out;
    double xp = xs[0], fp = f(xs[0]);
    f_first = fp;
    for (std::size_t i = 1; i < xs.size(); ++i) {
        const double fx = f(xs[i]);
        if ((fx >= 0) != (fp >= 0))
            out.push_back({refine_root(f, xp, xs[i], fp, fx, tol, algorithm, max_iterations), fp});
        xp = xs[i];
        fp = fx;
    }
    f_last = fp;
    return out;
}

}  // namespace ase::detail
