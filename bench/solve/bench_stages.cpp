// bench_stages: where a linear axyb_solve spends its time, stage by stage (figures, not a test).
//
// Reaches into libaxyb's internals (libaxyb/src/core.hpp) on purpose: the public call is timed by
// bench_solve; this splits it into the stages of axyb_solve for one m (default 1000) on the
// benchmark cell (cell.h): prepare_pairs (validation of every pair, quaternions of R_A and R_B,
// sum R_A), check_pairs (the Section III conditions), the method alone (from prepared pairs to X
// and Y, what OpenCV's calibrateRobotWorldHandEye computes) and the whole axyb_solve (adding the
// per-pair residuals and the diagnostics). Median and minimum of the calling thread's CPU time.
//
// Usage: bench_stages [--m M] [--repeats N]
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <vector>

#include "cell.h"
#include "core.hpp"

namespace
{

double now_us()
{
    timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec * 1e6 + (double)ts.tv_nsec * 1e-3;
}

struct Stat {
    double median, min;
};

template <class F> Stat time_it(int n, F f)
{
    std::vector<double> t((std::size_t)n);
    for (int r = 0; r < n; ++r) {
        const double t0 = now_us();
        f();
        t[(std::size_t)r] = now_us() - t0;
    }
    std::sort(t.begin(), t.end());
    return Stat{t[t.size() / 2], t.front()};
}

} // namespace

int main(int argc, char **argv)
{
    std::size_t m = 1000;
    int reps = 301;
    for (int i = 1; i < argc; ++i) {
        if (std::strcmp(argv[i], "--m") == 0 && i + 1 < argc) {
            m = std::strtoul(argv[++i], nullptr, 10);
        } else if (std::strcmp(argv[i], "--repeats") == 0 && i + 1 < argc) {
            reps = std::atoi(argv[++i]);
        } else {
            std::printf("usage: bench_stages [--m M] [--repeats N]\n"
                        "Time of each stage of a linear axyb_solve (us, median / min).\n");
            return std::strcmp(argv[i], "--help") == 0 ? 0 : 2;
        }
    }
    if (m < 3 || m > 100000 || reps < 1) {
        std::fprintf(stderr, "bench_stages: --m wants 3..100000 and --repeats >= 1\n");
        return 2;
    }
    axyb_transform X, Y;
    make_cell(&X, &Y);
    std::vector<axyb_pair> pairs(m);
    std::vector<axyb_residual> res(m);
    make_pairs(&X, &Y, pairs.data(), m);
    axyb::Prepared prep;
    axyb_error err;
    axyb_diagnostics diag;
    if (axyb::prepare_pairs(pairs.data(), m, AXYB_ROT_TOL, &prep, &err) != AXYB_OK) {
        std::fprintf(stderr, "bench_stages: %s\n", err.message);
        return 1;
    }
    const Stat sp =
        time_it(reps, [&] { axyb::prepare_pairs(pairs.data(), m, AXYB_ROT_TOL, &prep, &err); });
    const Stat sc = time_it(reps, [&] { axyb::check_pairs(m, prep, &diag, &err); });
    const axyb_method methods[3] = {AXYB_METHOD_ZHUANG, AXYB_METHOD_SHAH, AXYB_METHOD_LI};
    Stat own[3], all[3];
    for (int k = 0; k < 3; ++k) {
        axyb::LinearOut out;
        own[k] = time_it(reps, [&] {
            if (k == 0)
                axyb::solve_zhuang(pairs.data(), m, &prep, &out, &err);
            else if (k == 1)
                axyb::solve_shah(pairs.data(), m, &prep, &out, &err);
            else
                axyb::solve_li(pairs.data(), m, &prep, &out, &err);
        });
        axyb_options o;
        axyb_options_default(&o);
        o.method = methods[k];
        axyb_result r;
        all[k] = time_it(reps, [&] { axyb_solve(pairs.data(), m, &o, &r, res.data(), &err); });
    }
    std::printf("# stages of axyb_solve at m = %zu, us (median / min of %d), one thread\n", m,
                reps);
    std::printf("# data: Table I PUMA, eq. (41) BASE/TOOL, Table II noise level 1\n");
    auto row = [](const char *name, const Stat(&v)[3], bool with_min) {
        std::printf("%-34s", name);
        for (const Stat &s : v)
            if (with_min)
                std::printf("  %7.1f / %6.1f", s.median, s.min);
            else
                std::printf("  %7.1f         ", s.median);
        std::printf("\n");
    };
    std::printf("%-34s  %16s  %16s  %16s\n", "stage (median / min)", "zhuang", "shah", "li");
    const Stat shared_p[3] = {sp, sp, sp}, shared_c[3] = {sc, sc, sc};
    row("prepare_pairs (shared)", shared_p, true);
    row("check_pairs (shared)", shared_c, true);
    row("method alone (prepared -> X, Y)", own, true);
    Stat rest[3];
    for (int k = 0; k < 3; ++k)
        rest[k] = Stat{all[k].median - sp.median - sc.median - own[k].median, 0.0};
    row("rest (residuals, diagnostics)", rest, false);
    row("whole axyb_solve", all, true);
    return 0;
}
