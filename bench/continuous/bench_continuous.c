/* Calibration from continuous motion against stop-and-go stations over the same time (issue 13).
 *
 * For each mode, the real axybd and the real axyb-sim-cell over LCM on loopback (ttl=0):
 *   continuous: axyb-sim-cell --motion continuous --seconds S --time-offset-ms D --jitter-ms J,
 *               axybd [station] mode = continuous ([continuous] window_s = S, solve_interval_s);
 *   stations:   the same late tracker, stations planned to fill the same S seconds (dwell 2 s,
 *               move 1.75 s), axybd mode = stations.
 * Figures: |delta_hat - D| and its std (continuous), BASE/TOOL errors against the simulator's
 * truth, the solve times axybd logged (continuous: wall and CPU on its worker thread, the
 * window copy on its loop), axybd's CPU (utime + stime of the whole process over the motion,
 * and per thread from schedstat) and peak RSS.
 *
 * Run: build/bench/continuous/bench_continuous [--seconds 60] [--offset-ms 23] [--jitter-ms 1]
 *      [--tracker-hz 200] [--joints-hz 250] [--interval-s 10] [--pair-spacing-ms auto|MS]
 *      [--dejitter 1|0] [--port 7861] [--only continuous|stations]
 * Prints figures; never passes or fails on them. */
#include <fcntl.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <lcm/lcm.h>

#include "axyb/axyb.h"
#include "axyb_calibration_t.h"

/* The simulator's default truth (eq. (41), orthonormalised), as axyb-sim-cell --help prints it,
 * read back from its own output would need a parser; simcell.h is linked instead. */
#include "simcell.h"

typedef struct got {
    int n;
    int64_t last_mono_us;
    axyb_transform tool, base;
    int pairs, cont_pairs, has_offset, status;
    double late_ms, late_std_ms, std_tool_pos, std_base_pos;
} got;

static int64_t mono_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

static void on_cal(const lcm_recv_buf_t *rb, const char *ch, const axyb_calibration_t *m,
                   void *user)
{
    (void)rb;
    (void)ch;
    got *g = user;
    g->n++;
    g->last_mono_us = mono_us();
    axyb_quat q = {m->tool_in_flange.orientation[0], m->tool_in_flange.orientation[1],
                   m->tool_in_flange.orientation[2], m->tool_in_flange.orientation[3]};
    axyb_quat_to_matrix(&q, g->tool.R);
    memcpy(g->tool.t, m->tool_in_flange.position, sizeof g->tool.t);
    axyb_quat b = {m->base_in_world.orientation[0], m->base_in_world.orientation[1],
                   m->base_in_world.orientation[2], m->base_in_world.orientation[3]};
    axyb_quat_to_matrix(&b, g->base.R);
    memcpy(g->base.t, m->base_in_world.position, sizeof g->base.t);
    g->pairs = m->num_pairs;
    g->cont_pairs = m->continuous_pairs;
    g->has_offset = m->has_time_offset;
    g->late_ms = m->tracker_late_ms;
    g->late_std_ms = m->tracker_late_std_ms;
    g->status = m->status;
    g->std_tool_pos = sqrt(m->tool_std_translation[0] * m->tool_std_translation[0] +
                           m->tool_std_translation[1] * m->tool_std_translation[1] +
                           m->tool_std_translation[2] * m->tool_std_translation[2]);
    g->std_base_pos = sqrt(m->base_std_translation[0] * m->base_std_translation[0] +
                           m->base_std_translation[1] * m->base_std_translation[1] +
                           m->base_std_translation[2] * m->base_std_translation[2]);
}

static void errors(const axyb_transform *e, const axyb_transform *t, double *pos, double *rot)
{
    double d = 0;
    for (int i = 0; i < 3; i++)
        d += (e->t[i] - t->t[i]) * (e->t[i] - t->t[i]);
    *pos = sqrt(d);
    *rot = axyb_rotation_angle_between(e->R, t->R) * 180 / M_PI;
}

static double proc_cpu_s(pid_t pid)
{
    char path[64], buf[1024];
    snprintf(path, sizeof path, "/proc/%d/stat", (int)pid);
    FILE *f = fopen(path, "r");
    if (f == NULL)
        return -1;
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = '\0';
    char *p = strrchr(buf, ')');
    unsigned long ut = 0, st = 0;
    if (p == NULL ||
        sscanf(p + 2, "%*c %*d %*d %*d %*d %*d %*u %*u %*u %*u %*u %lu %lu", &ut, &st) != 2)
        return -1;
    return (double)(ut + st) / (double)sysconf(_SC_CLK_TCK);
}

/* Per-thread run time (schedstat, ns) of pid's threads, in tid order (the main loop first),
 * and their names (axybd-solve: continuous.c's worker; LCM's receive thread keeps axybd's). */
static int thread_cpu(pid_t pid, double *cpu, char (*name)[16], int max)
{
    int n = 0;
    for (int tid = pid; tid < pid + 64 && n < max; tid++) {
        char path[96];
        snprintf(path, sizeof path, "/proc/%d/task/%d/schedstat", (int)pid, tid);
        FILE *f = fopen(path, "r");
        if (f == NULL)
            continue;
        unsigned long long ns = 0;
        if (fscanf(f, "%llu", &ns) == 1) {
            snprintf(path, sizeof path, "/proc/%d/task/%d/comm", (int)pid, tid);
            FILE *g = fopen(path, "r");
            name[n][0] = '\0';
            if (g && fgets(name[n], 16, g))
                name[n][strcspn(name[n], "\n")] = '\0';
            if (g)
                fclose(g);
            cpu[n++] = (double)ns * 1e-9;
        }
        fclose(f);
    }
    return n;
}

static long proc_kb(pid_t pid, const char *key)
{
    char path[64], line[256];
    snprintf(path, sizeof path, "/proc/%d/status", (int)pid);
    FILE *f = fopen(path, "r");
    long v = -1;
    while (f && fgets(line, sizeof line, f))
        if (strncmp(line, key, strlen(key)) == 0)
            v = strtol(line + strlen(key), NULL, 10);
    if (f)
        fclose(f);
    return v;
}

static pid_t spawn(char *const argv[], const char *log)
{
    pid_t pid = fork();
    if (pid == 0) {
        int fd = open(log, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        dup2(fd, 1);
        dup2(fd, 2);
        execv(argv[0], argv);
        _exit(127);
    }
    return pid;
}

static void pump(lcm_t *lcm, double s)
{
    int64_t end = mono_us() + (int64_t)(s * 1e6);
    while (mono_us() < end)
        lcm_handle_timeout(lcm, 50);
}

typedef struct params {
    double seconds, offset_ms, jitter_ms, tracker_hz, joints_hz, interval_s, spacing_ms;
    int dejitter;
    int port;
} params;

/* The solve lines of axybd's log: "solve W ms (cpu C ms) ..., window copy K ms" (continuous) or
 * "... (W ms)" after a station solve. */
static void log_figures(const char *log, int continuous)
{
    FILE *f = fopen(log, "r");
    if (!f)
        return;
    char line[1024];
    int n = 0;
    double wmax = 0, wsum = 0, cmax = 0, csum = 0, kmax = 0, wlast = 0, clast = 0;
    while (fgets(line, sizeof line, f)) {
        double w, c, k;
        const char *p;
        if (continuous && (p = strstr(line, "; solve ")) &&
            sscanf(p, "; solve %lf ms (cpu %lf ms) on the worker, window copy %lf ms", &w, &c,
                   &k) == 3) {
            n++;
            wsum += w;
            csum += c;
            wmax = fmax(wmax, w);
            cmax = fmax(cmax, c);
            kmax = fmax(kmax, k);
            wlast = w;
            clast = c;
        } else if (!continuous && strstr(line, "solved") && (p = strrchr(line, '(')) &&
                   sscanf(p, "(%lf ms)", &w) == 1) {
            n++;
            wsum += w;
            wmax = fmax(wmax, w);
            wlast = w;
        }
    }
    fclose(f);
    if (continuous)
        printf("  solves: %d on the worker, wall mean %.0f ms max %.0f ms last %.0f ms; CPU mean "
               "%.0f ms max %.0f ms last %.0f ms; window copy on the loop max %.2f ms\n",
               n, n ? wsum / n : 0, wmax, wlast, n ? csum / n : 0, cmax, clast, kmax);
    else
        printf("  solves: %d on the loop, mean %.1f ms max %.1f ms last %.1f ms\n", n,
               n ? wsum / n : 0, wmax, wlast);
}

static void run(const params *P, int continuous, const char *dir)
{
    char url[128], cfg[700], logd[700], logs[700];
    snprintf(url, sizeof url, "udpm://239.255.76.67:%d?ttl=0", P->port + (continuous ? 0 : 1));
    snprintf(cfg, sizeof cfg, "%s/%s.conf", dir, continuous ? "continuous" : "stations");
    snprintf(logd, sizeof logd, "%s/axybd-%s.log", dir, continuous ? "continuous" : "stations");
    snprintf(logs, sizeof logs, "%s/sim-%s.log", dir, continuous ? "continuous" : "stations");
    char state[700];
    snprintf(state, sizeof state, "%s/state-%s", dir, continuous ? "continuous" : "stations");
    mkdir(state, 0755);
    char spacing[32] = "auto"; /* axybd's default; a negative --pair-spacing-ms too */
    if (P->spacing_ms >= 0)
        snprintf(spacing, sizeof spacing, "%g", P->spacing_ms);
    FILE *f = fopen(cfg, "w");
    if (!f) {
        perror(cfg);
        exit(1);
    }
    fprintf(f,
            "[lcm]\nurl = %s\n\n[robot]\nmodel = puma560\n\n[state]\ndirectory = %s\n\n"
            "[station]\nmode = %s\n\n[continuous]\nwindow_s = %g\nsolve_interval_s = %g\n"
            "pair_spacing_ms = %s\ndejitter = %s\n",
            url, state, continuous ? "continuous" : "stations", P->seconds < 5 ? 5 : P->seconds,
            P->interval_s, spacing, P->dejitter ? "true" : "false");
    fclose(f);

    lcm_t *lcm = lcm_create(url);
    if (!lcm) {
        fprintf(stderr, "cannot open %s\n", url);
        exit(1);
    }
    got g;
    memset(&g, 0, sizeof g);
    axyb_calibration_t_subscription_t *sub =
        axyb_calibration_t_subscribe(lcm, "AXYB_CALIBRATION", on_cal, &g);
    char *dargv[] = {AXYB_BINARY_DIR "/daemon/axybd", "--config", cfg, NULL};
    pid_t daemon = spawn(dargv, logd);
    pump(lcm, 1.0);

    char secs[32], off[32], jit[32], th[32], jh[32], stations[32];
    snprintf(secs, sizeof secs, "%g", P->seconds);
    snprintf(off, sizeof off, "%g", P->offset_ms);
    snprintf(jit, sizeof jit, "%g", P->jitter_ms);
    snprintf(th, sizeof th, "%g", P->tracker_hz);
    snprintf(jh, sizeof jh, "%g", P->joints_hz);
    /* K stations of 2 s dwell and 1.75 s moves fill S seconds: 2 K + 1.75 (K - 1) <= S. */
    int k = (int)floor((P->seconds + 1.75) / 3.75);
    snprintf(stations, sizeof stations, "%d", k < 3 ? 3 : k);
    char *cargv[] = {AXYB_BINARY_DIR "/tools/sim/axyb-sim-cell",
                     "--motion",
                     "continuous",
                     "--seconds",
                     secs,
                     "--time-offset-ms",
                     off,
                     "--jitter-ms",
                     jit,
                     "--tracker-hz",
                     th,
                     "--joints-hz",
                     jh,
                     "--lcm-url",
                     url,
                     NULL};
    char *sargv[] = {AXYB_BINARY_DIR "/tools/sim/axyb-sim-cell",
                     "--stations",
                     stations,
                     "--dwell",
                     "2",
                     "--move",
                     "1.75",
                     "--once",
                     "--time-offset-ms",
                     off,
                     "--jitter-ms",
                     jit,
                     "--tracker-hz",
                     th,
                     "--joints-hz",
                     jh,
                     "--lcm-url",
                     url,
                     NULL};
    double cpu0 = proc_cpu_s(daemon);
    double th0[8] = {0}, th1[8] = {0};
    char names[8][16];
    int nth0 = thread_cpu(daemon, th0, names, 8);
    int64_t t0 = mono_us();
    pid_t sim = spawn(continuous ? cargv : sargv, logs);
    int st = 0;
    while (waitpid(sim, &st, WNOHANG) == 0)
        lcm_handle_timeout(lcm, 50);
    int64_t t_end = mono_us();
    double cpu_end = proc_cpu_s(daemon);
    /* The solve of the whole window comes up to interval_s after the motion, plus its time. */
    int before = g.n;
    while (continuous && g.n == before && mono_us() - t_end < (int64_t)((P->interval_s + 30) * 1e6))
        lcm_handle_timeout(lcm, 50);
    pump(lcm, 0.3);
    int64_t t1 = mono_us();
    double cpu1 = proc_cpu_s(daemon);
    int nth1 = thread_cpu(daemon, th1, names, 8);
    long hwm = proc_kb(daemon, "VmHWM:");
    kill(daemon, SIGTERM);
    waitpid(daemon, NULL, 0);
    axyb_calibration_t_unsubscribe(lcm, sub);
    lcm_destroy(lcm);

    simcell_config truth;
    simcell_config_default(&truth);
    double tp, tr, bp, br;
    errors(&g.tool, &truth.tool_in_flange, &tp, &tr);
    errors(&g.base, &truth.base_in_world, &bp, &br);
    double wall = (t1 - t0) / 1e6;
    printf("%s (%g s of motion, tracker %g Hz late %g ms jitter U[-%g,%g] ms, joints %g Hz; "
           "sim exit %d):\n",
           continuous ? "continuous" : "stations", P->seconds, P->tracker_hz, P->offset_ms,
           P->jitter_ms, P->jitter_ms, P->joints_hz, WIFEXITED(st) ? WEXITSTATUS(st) : -1);
    printf("  %d calibrations; last: status %d, %d pairs (%d continuous)\n", g.n, g.status, g.pairs,
           g.cont_pairs);
    if (g.has_offset)
        printf("  tracker late %.4f ms, std %.4f ms: |delta_hat - D| = %.4f ms\n", g.late_ms,
               g.late_std_ms, fabs(g.late_ms - P->offset_ms));
    printf("  TOOL error %.4f mm %.5f deg (std %.4f mm), BASE error %.4f mm %.5f deg (std %.4f "
           "mm)\n",
           tp, tr, g.std_tool_pos, bp, br, g.std_base_pos);
    printf("  axybd CPU %.2f s over %.1f s = %.1f %% of one core (whole process, utime+stime)",
           cpu1 - cpu0, wall, 100 * (cpu1 - cpu0) / wall);
    if (nth0 == nth1) {
        printf("; threads (schedstat, tid order: the loop first):");
        for (int i = 0; i < nth1; i++)
            printf(" %s %.1f %%", names[i], 100 * (th1[i] - th0[i]) / wall);
    }
    printf("\n  axybd CPU during the motion only: %.2f s over %.1f s = %.1f %%\n", cpu_end - cpu0,
           (t_end - t0) / 1e6, 100 * (cpu_end - cpu0) / ((t_end - t0) / 1e6));
    printf("  peak RSS %.1f MB\n", hwm / 1024.0);
    log_figures(logd, continuous);
}

int main(int argc, char **argv)
{
    params P = {60, 23, 1, 200, 250, 10, -1, 1, 7861};
    const char *only = NULL;
    for (int i = 1; i + 1 < argc; i += 2) {
        const char *o = argv[i], *v = argv[i + 1];
        if (strcmp(o, "--seconds") == 0)
            P.seconds = atof(v);
        else if (strcmp(o, "--offset-ms") == 0)
            P.offset_ms = atof(v);
        else if (strcmp(o, "--jitter-ms") == 0)
            P.jitter_ms = atof(v);
        else if (strcmp(o, "--tracker-hz") == 0)
            P.tracker_hz = atof(v);
        else if (strcmp(o, "--joints-hz") == 0)
            P.joints_hz = atof(v);
        else if (strcmp(o, "--interval-s") == 0)
            P.interval_s = atof(v);
        else if (strcmp(o, "--pair-spacing-ms") == 0)
            P.spacing_ms = strcmp(v, "auto") == 0 ? -1.0 : atof(v);
        else if (strcmp(o, "--dejitter") == 0)
            P.dejitter = atoi(v);
        else if (strcmp(o, "--port") == 0)
            P.port = atoi(v);
        else if (strcmp(o, "--only") == 0)
            only = v;
        else {
            fprintf(stderr, "bench_continuous: unknown option %s (see the top of the source)\n", o);
            return 2;
        }
    }
    char dir[600];
    snprintf(dir, sizeof dir, "%s/bench/continuous/run-XXXXXX", AXYB_BINARY_DIR);
    if (!mkdtemp(dir)) {
        perror(dir);
        return 1;
    }
    printf("bench_continuous: logs in %s\n", dir);
    if (!only || strcmp(only, "continuous") == 0)
        run(&P, 1, dir);
    if (!only || strcmp(only, "stations") == 0)
        run(&P, 0, dir);
    return 0;
}
