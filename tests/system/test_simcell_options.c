/* The cell's shared command-line options (tools/sim/simcell_options.c): each option lands in its
 * simcell_config field, bad values are refused with a message naming the option, the value and
 * the range, unknown names are left to the caller, and the help fragment lists what it claims. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "simcell.h"

static int apply(simcell_config *cfg, const char **truth, const char *name, const char *arg,
                 char *err, size_t n)
{
    err[0] = '\0';
    return simcell_option(name, arg, cfg, truth, err, n);
}

static void test_applies_every_option(void **state)
{
    (void)state;
    simcell_config cfg;
    simcell_config_default(&cfg);
    const char *truth = NULL;
    char err[160];
    assert_int_equal(apply(&cfg, &truth, "truth", "/tmp/t.json", err, sizeof err), 1);
    assert_string_equal(truth, "/tmp/t.json");
    assert_int_equal(apply(&cfg, &truth, "seed", "18446744073709551615", err, sizeof err), 1);
    assert_true(cfg.seed == 18446744073709551615ull);
    assert_int_equal(apply(&cfg, &truth, "stations", "10000", err, sizeof err), 1);
    assert_int_equal(cfg.stations, 10000);
    assert_int_equal(apply(&cfg, &truth, "dwell", "0.25", err, sizeof err), 1);
    assert_true(cfg.dwell_s == 0.25);
    assert_int_equal(apply(&cfg, &truth, "move", "1e-3", err, sizeof err), 1);
    assert_true(cfg.move_s == 1e-3);
    assert_int_equal(apply(&cfg, &truth, "noise-rot", "0.5", err, sizeof err), 1);
    assert_true(cfg.noise_rot_deg == 0.5);
    assert_int_equal(apply(&cfg, &truth, "noise-pos", "0", err, sizeof err), 1);
    assert_true(cfg.noise_pos == 0);
    assert_int_equal(apply(&cfg, &truth, "joint-noise", "90", err, sizeof err), 1);
    assert_true(cfg.joint_noise_deg == 90);
    assert_int_equal(apply(&cfg, &truth, "dropout", "1", err, sizeof err), 1);
    assert_true(cfg.dropout_prob == 1);
    assert_int_equal(apply(&cfg, &truth, "moving-station", "3", err, sizeof err), 1);
    assert_int_equal(cfg.moving_station, 3);
    assert_int_equal(apply(&cfg, &truth, "creep", "-2.5", err, sizeof err), 1);
    assert_true(cfg.creep_deg_s == -2.5);
    assert_int_equal(apply(&cfg, &truth, "hidden-station", "-1", err, sizeof err), 1);
    assert_int_equal(cfg.hidden_station, -1);
    assert_int_equal(apply(&cfg, &truth, "bump-at", "12.5", err, sizeof err), 1);
    assert_true(cfg.bump_at_s == 12.5);
    assert_int_equal(apply(&cfg, &truth, "bump", "1,-2,0.5,0.1,-180,180", err, sizeof err), 1);
    assert_true(cfg.bump[0] == 1 && cfg.bump[1] == -2 && cfg.bump[2] == 0.5 && cfg.bump[3] == 0.1 &&
                cfg.bump[4] == -180 && cfg.bump[5] == 180);
    assert_int_equal(apply(&cfg, &truth, "tool-bump", "0,0,1,0,0,0.5", err, sizeof err), 1);
    assert_true(cfg.tool_bump[2] == 1 && cfg.tool_bump[5] == 0.5);
    const char *bad[] = {"1,2,3,4,5", "1,2,3,4,5,6,7", "1,2,3,4,5,181", "a,0,0,0,0,0", "", NULL};
    for (int i = 0; bad[i]; i++) {
        assert_int_equal(apply(&cfg, &truth, "bump", bad[i], err, sizeof err), -1);
        assert_non_null(strstr(err, "--bump: '"));
    }
    assert_true(cfg.bump[0] == 1 && cfg.bump[5] == 180); /* unchanged by the refusals */
}

static void test_refuses_bad_values(void **state)
{
    (void)state;
    simcell_config cfg, before;
    simcell_config_default(&cfg);
    before = cfg;
    const char *truth = NULL;
    char err[160];
    assert_int_equal(apply(&cfg, &truth, "seed", "-1", err, sizeof err), -1);
    assert_string_equal(err, "--seed: '-1' is not an unsigned integer");
    assert_int_equal(apply(&cfg, &truth, "seed", "99999999999999999999", err, sizeof err), -1);
    assert_int_equal(apply(&cfg, &truth, "seed", "", err, sizeof err), -1);
    assert_int_equal(apply(&cfg, &truth, "stations", "0", err, sizeof err), -1);
    assert_string_equal(err, "--stations: '0' is not an integer in [1, 10000]");
    assert_int_equal(apply(&cfg, &truth, "stations", "2.5", err, sizeof err), -1);
    assert_int_equal(apply(&cfg, &truth, "dwell", "0", err, sizeof err), -1);
    assert_string_equal(err, "--dwell: '0' is not a number in [0.001, 1e+06]");
    assert_int_equal(apply(&cfg, &truth, "move", "nan", err, sizeof err), -1);
    assert_int_equal(apply(&cfg, &truth, "joint-noise", "91", err, sizeof err), -1);
    assert_string_equal(err, "--joint-noise: '91' is not a number in [0, 90]");
    assert_int_equal(apply(&cfg, &truth, "dropout", "1.5", err, sizeof err), -1);
    assert_int_equal(apply(&cfg, &truth, "moving-station", "-2", err, sizeof err), -1);
    assert_string_equal(err, "--moving-station: '-2' is not an integer in [-1, 9999]");
    assert_int_equal(apply(&cfg, &truth, "creep", "1x", err, sizeof err), -1);
    /* Nothing changed by a refused value. */
    assert_memory_equal(&cfg, &before, sizeof cfg);
    assert_null(truth);
}

static void test_unknown_name_left_to_caller(void **state)
{
    (void)state;
    simcell_config cfg, before;
    simcell_config_default(&cfg);
    before = cfg;
    const char *truth = NULL;
    char err[160];
    assert_int_equal(apply(&cfg, &truth, "speed", "2", err, sizeof err), 0);
    assert_non_null(strstr(err, "--speed"));
    assert_memory_equal(&cfg, &before, sizeof cfg);
}

static void test_parsers(void **state)
{
    (void)state;
    char err[160];
    double d = 7;
    long l = 7;
    assert_int_equal(simcell_parse_double("rate", "250", 0.1, 1e4, &d, err, sizeof err), 0);
    assert_true(d == 250);
    assert_int_equal(simcell_parse_double("rate", "0", 0.1, 1e4, &d, err, sizeof err), -1);
    assert_string_equal(err, "--rate: '0' is not a number in [0.1, 10000]");
    assert_true(d == 250);
    assert_int_equal(simcell_parse_long("fd", "12", 0, 1000000, &l, err, sizeof err), 0);
    assert_int_equal(l, 12);
    assert_int_equal(simcell_parse_long("fd", "12a", 0, 1000000, &l, err, sizeof err), -1);
    assert_string_equal(err, "--fd: '12a' is not an integer in [0, 1000000]");
    assert_int_equal(l, 12);
}

static char *help(unsigned which)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    assert_non_null(f);
    simcell_options_help(f, which);
    assert_int_equal(fclose(f), 0);
    return buf;
}

static void test_help_lists_only_the_groups_asked(void **state)
{
    (void)state;
    char *h = help(SIMCELL_OPT_TRUTH | SIMCELL_OPT_PLAN | SIMCELL_OPT_JOINT_NOISE);
    assert_non_null(strstr(h, "  --truth FILE "));
    assert_non_null(strstr(h, "  --seed N            plan and noise seed (default 1)\n"));
    assert_non_null(strstr(h, "  --stations K        stations in the plan (default 12)\n"));
    assert_non_null(strstr(h, "(default 2)\n"));
    assert_non_null(strstr(h, "  --move S "));
    assert_non_null(strstr(h, "  --joint-noise DEG "));
    assert_null(strstr(h, "--dropout"));
    assert_null(strstr(h, "--noise-rot"));
    assert_null(strstr(h, "--creep"));
    free(h);
    h = help(SIMCELL_OPT_DROPOUT | SIMCELL_OPT_EVENTS | SIMCELL_OPT_TRACKER_NOISE);
    assert_non_null(strstr(h, "--dropout P "));
    assert_non_null(strstr(h, "--noise-pos MM "));
    assert_non_null(strstr(h, "--moving-station K "));
    assert_non_null(strstr(h, "--hidden-station K "));
    assert_null(strstr(h, "--seed"));
    free(h);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_applies_every_option),
        cmocka_unit_test(test_refuses_bad_values),
        cmocka_unit_test(test_unknown_name_left_to_caller),
        cmocka_unit_test(test_parsers),
        cmocka_unit_test(test_help_lists_only_the_groups_asked),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
