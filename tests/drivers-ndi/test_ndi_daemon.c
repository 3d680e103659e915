/* axybd with `[tracker] source = ndi` on axyb-sim-ndi's pty (BX at 115200, a real termios
 * handshake) and joints over real LCM from axyb-sim-cell (same --seed and plan, so both describe
 * the same motion): the published calibration must converge to the simulated cell's truth. */
#include <math.h>
#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "proc.h"
#include "simcell.h"
#include "syshelp.h"

#define PORT        7782
#define STATIONS    "7"
#define TOL_POS     0.1
#define TOL_ROT_DEG 0.01

static void test_daemon_ndi_converges(void **state)
{
    (void)state;
    char dir[600], url[128], cfg[700], logd[700], logs[700], link[700];
    sys_tmpdir("ndi_daemon", dir, sizeof dir);
    sys_url(PORT, url, sizeof url);
    snprintf(cfg, sizeof cfg, "%s/axybd.conf", dir);
    snprintf(logd, sizeof logd, "%s/axybd.log", dir);
    snprintf(logs, sizeof logs, "%s/sim-cell.log", dir);
    snprintf(link, sizeof link, "%s/ndi-tty", dir);

    /* The tracker's pty is named by a symlink the simulator keeps, so the config is written
     * before the simulator runs (as a udev symlink would be named on a real cell). */
    FILE *f = fopen(cfg, "w");
    assert_non_null(f);
    fprintf(f,
            "[lcm]\nurl = %s\n\n"
            "[tracker]\nsource = ndi\ndevice = %s\nbaud = 115200\nmode = bx\nrate_hz = 60\n"
            "frame_hz = 60\n\n"
            "[joints]\nsource = lcm\nchannel = AXYB_JOINTS\n\n"
            "[robot]\nmodel = puma560\n\n[state]\ndirectory = %s\n\n"
            "[station]\nsettle_time = 0.6\n\n[solve]\nmethod = auto\nmin_pairs = 3\n",
            url, link, dir);
    fclose(f);

    sys_listener l;
    assert_int_equal(sys_listen(&l, url), 0);
    char *daemon_argv[] = {AXYB_BINARY_DIR "/daemon/axybd", "--config", cfg, NULL};
    pid_t daemon = sys_spawn(daemon_argv, logd, NULL);
    assert_true(daemon > 0);
    sys_pump(&l, 1.0, 0);

    /* Both simulators start back to back: their plans (same seed) run on the same clock to a
     * few milliseconds; each dwell is 1.5 s and the daemon settles 0.6 s into it. */
    child ndi;
    char bin[512], path[256];
    char *ndi_argv[] = {(char *)test_bin("tools/sim-ndi/axyb-sim-ndi", bin, sizeof bin),
                        "--quiet",
                        "--link",
                        link,
                        "--seed",
                        "21",
                        "--stations",
                        STATIONS,
                        "--dwell",
                        "1.5",
                        "--move",
                        "1.0",
                        NULL};
    assert_int_equal(child_start(&ndi, ndi_argv), 0);
    assert_int_equal(child_line(&ndi, path, sizeof path, 5000), 1);
    char *sim_argv[] = {AXYB_BINARY_DIR "/tools/sim/axyb-sim-cell",
                        "--seed",
                        "21",
                        "--stations",
                        STATIONS,
                        "--dwell",
                        "1.5",
                        "--move",
                        "1.0",
                        "--lcm-url",
                        url,
                        "--once",
                        "--quiet",
                        NULL};
    pid_t cell = sys_spawn(sim_argv, logs, NULL);
    assert_true(cell > 0);

    int stations = atoi(STATIONS);
    double plan = stations * 1.5 + (stations - 1) * 1.0;
    sys_pump(&l, plan + 10.0, stations);
    int cell_rc = sys_wait(cell, 10.0);
    sys_pump(&l, 1.5, 0);
    sys_unlisten(&l);
    int daemon_rc = sys_stop(daemon, 10.0);
    child_stop(&ndi);

    simcell_config truth;
    simcell_config_default(&truth);
    double tp, tr, bp, br;
    sys_errors(&l.cal.tool, &truth.tool_in_flange, &tp, &tr);
    sys_errors(&l.cal.base, &truth.base_in_world, &bp, &br);
    printf("[ndi] %d calibrations, last: %d pairs, status %d; TOOL %.4f mm %.5f deg, BASE %.4f mm "
           "%.5f deg; status %s, %d pairs, %d rejected (%s); cell rc %d, axybd rc %d\n",
           l.cal.received, l.cal.num_pairs, l.cal.status, tp, tr, bp, br, l.status.state,
           l.status.pairs, l.status.stations_rejected, l.status.last_rejection, cell_rc, daemon_rc);
    if (!(l.cal.received > 0 && tp <= TOL_POS && bp <= TOL_POS))
        sys_dump(logd);
    assert_int_equal(cell_rc, 0);
    assert_true(l.cal.received > 0);
    assert_int_equal(l.cal.status, 0);
    /* Every station but possibly one cut by start-up skew gives a pair. */
    assert_true(l.cal.num_pairs >= stations - 1);
    assert_true(tp <= TOL_POS && bp <= TOL_POS);
    assert_true(tr <= TOL_ROT_DEG && br <= TOL_ROT_DEG);
    assert_int_equal(daemon_rc, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_daemon_ndi_converges)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
