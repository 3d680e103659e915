/* axybd config parser: defaults, every key, and every error with its line. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmocka.h>

#include "config.h"
#include "testutil.h"

static config cfg;
static config_errors errs;

static int parse(const char *text)
{
    return config_parse(text, strlen(text), &cfg, &errs);
}

/* The error at `line` contains `needle`. */
static void expect_error(int line, const char *needle)
{
    for (int i = 0; i < errs.count; i++) {
        if (errs.items[i].line == line && strstr(errs.items[i].message, needle) != NULL)
            return;
    }
    for (int i = 0; i < errs.count; i++)
        print_message("  have %d: %s\n", errs.items[i].line, errs.items[i].message);
    fail_msg("no error at line %d containing '%s'", line, needle);
}

static void test_batch_ms_range(void **state)
{
    (void)state;
    assert_int_equal(parse("[lcm]\nbatch_ms = 0\n"), 0); /* 0: no batching */
    assert_near(cfg.batch_ms, 0, 0);
    assert_int_equal(parse("[lcm]\nbatch_ms = 51\n"), -1);
    expect_error(2, "batch_ms: 51 is out of range [0, 50]");
    assert_int_equal(parse("[lcm]\n\nbatch_ms = -1\n"), -1);
    expect_error(3, "out of range");
}

/* [station] max_age: seconds, 0 = any age; not applied to a file:// replay (its stamps are in
 * the past by design), whether the URL is [lcm] url or $LCM_DEFAULT_URL. */
static void test_max_age(void **state)
{
    (void)state;
    assert_int_equal(parse("[station]\nmax_age = 7.5\n"), 0);
    assert_near(cfg.max_age, 7.5, 0);
    unsetenv("LCM_DEFAULT_URL");
    assert_near(config_max_age(&cfg), 7.5, 0);
    assert_int_equal(parse("[station]\nmax_age = 0\n"), 0);
    assert_near(config_max_age(&cfg), 0, 0);
    assert_int_equal(parse("[lcm]\nurl = file:///tmp/x.lcm?speed=0\n[station]\nmax_age = 3\n"), 0);
    assert_int_equal(config_lcm_replayed(&cfg), 1);
    assert_near(config_max_age(&cfg), 0, 0);
    assert_int_equal(parse("[station]\nmax_age = 3\n"), 0);
    setenv("LCM_DEFAULT_URL", "file:///tmp/x.lcm?speed=0", 1);
    assert_near(config_max_age(&cfg), 0, 0);
    setenv("LCM_DEFAULT_URL", "udpm://239.255.76.67:7667?ttl=0", 1);
    assert_near(config_max_age(&cfg), 3, 0);
    unsetenv("LCM_DEFAULT_URL");
    assert_int_equal(parse("[station]\n\nmax_age = -1\n"), -1);
    expect_error(3, "max_age: -1 is out of range");
    assert_int_equal(parse("[station]\nmax_age = soon\n"), -1);
    expect_error(2, "max_age");
}

static void test_flood_keys_and_url(void **state)
{
    (void)state;
    assert_int_equal(parse("[lcm]\n"), 0);
    assert_int_equal(cfg.queue_capacity, 20);
    assert_int_equal(cfg.max_message_size, 4096);
    assert_int_equal(parse("[lcm]\nqueue_capacity = 500\nmax_message_size = 65536\n"), 0);
    assert_int_equal(cfg.queue_capacity, 500);
    assert_int_equal(cfg.max_message_size, 65536);
    assert_int_equal(parse("[lcm]\nqueue_capacity = 0\nmax_message_size = 100\n"), -1);
    expect_error(2, "queue_capacity: 0 is out of range");
    expect_error(3, "max_message_size: 100 is out of range");
    /* The udpm receiver's buffer, and the largest message a quarter of it. */
    assert_int_equal(cfg.input_buffer_bytes, 4 << 20);
    assert_int_equal(parse("[lcm]\ninput_buffer_bytes = 65536\nmax_message_size = 16384\n"), 0);
    assert_int_equal(cfg.input_buffer_bytes, 65536);
    assert_int_equal(parse("[lcm]\ninput_buffer_bytes = 65536\nmax_message_size = 16385\n"), -1);
    expect_error(3, "max_message_size: 16385 bytes is over a quarter of [lcm] input_buffer_bytes");
    assert_int_equal(parse("[lcm]\nmax_message_size = 16777216\n"), -1); /* > 4 MiB / 4 */
    expect_error(2, "over a quarter");
    assert_int_equal(parse("[lcm]\ninput_buffer_bytes = 1000\n"), -1);
    expect_error(2, "input_buffer_bytes: 1000 is out of range");
    /* The provider is checked here; udpm's own options by LCM when it is created. */
    assert_int_equal(parse("[lcm]\nurl = file:///tmp/x.lcm?speed=0\n"), 0);
    assert_int_equal(parse("[lcm]\nurl = udpm://239.255.76.67:7667?ttl=0\n"), 0);
    assert_int_equal(parse("[lcm]\nurl = udpm://10.1.2.3:7667\n"), -1); /* not multicast */
    expect_error(2, "'10.1.2.3' is not a multicast IPv4 address");
    assert_int_equal(parse("[lcm]\nurl = udpm://239.255.76.67:0\n"), -1);
    expect_error(2, "bad port");
    assert_int_equal(parse("[lcm]\n\nurl = nonsense://foo\n"), -1);
    expect_error(3, "is not an LCM URL");
    assert_int_equal(parse("[state]\ndirectory = var/lib/axyb\n"), -1);
    expect_error(2, "relative path");
}

static void test_defaults_and_shipped_file(void **state)
{
    (void)state;
    assert_int_equal(parse(""), 0);
    assert_string_equal(cfg.tracker.channel, "AXYB_TRACKER");
    assert_string_equal(cfg.joints.channel, "AXYB_JOINTS");
    assert_string_equal(cfg.calibration_channel, "AXYB_CALIBRATION");
    assert_string_equal(cfg.status_channel, "AXYB_STATUS");
    assert_string_equal(cfg.command_channel, "AXYB_COMMAND");
    assert_string_equal(cfg.lcm_url, "");
    assert_int_equal(cfg.commands_enabled, 0);
    assert_string_equal(cfg.method, "auto");
    assert_int_equal(cfg.model.joints, 6); /* puma560 resolved */

    /* The shipped example documents exactly the defaults. */
    config shipped;
    assert_int_equal(config_load(AXYB_SOURCE_DIR "/daemon/axybd.conf", &shipped, &errs), 0);
    config def;
    config_default(&def);
    assert_string_equal(shipped.tracker.source, def.tracker.source);
    assert_near(shipped.settle_time, def.settle_time, 0);
    assert_near(shipped.joint_still_deg, def.joint_still_deg, 0);
    assert_near(shipped.spread_pos, def.spread_pos, 0);
    assert_near(shipped.spread_rot_deg, def.spread_rot_deg, 0);
    assert_int_equal(shipped.min_samples, def.min_samples);
    assert_near(shipped.max_dropout, def.max_dropout, 0);
    assert_near(shipped.max_latency, def.max_latency, 0);
    assert_near(shipped.max_future, def.max_future, 0);
    assert_near(shipped.max_age, def.max_age, 0);
    assert_near(def.max_age, 5, 0); /* like a command's freshness window */
    assert_near(shipped.batch_ms, def.batch_ms, 0);
    assert_true(def.batch_ms > 0 && def.batch_ms <= 5); /* the latency budget is 10 ms */
    assert_int_equal(shipped.min_pairs, def.min_pairs);
    assert_int_equal(shipped.max_pairs, def.max_pairs);
    assert_int_equal(shipped.robust, def.robust);
    assert_int_equal(shipped.kinematics, def.kinematics);
    assert_int_equal(shipped.kinematics_min_pairs, def.kinematics_min_pairs);
    assert_int_equal(shipped.commands_enabled, def.commands_enabled);
    assert_string_equal(shipped.state_directory, def.state_directory);
    assert_string_equal(shipped.lcm_url, "");
    assert_int_equal(shipped.drift_enabled, def.drift_enabled);
    assert_near(shipped.drift_alpha, def.drift_alpha, 0);
    assert_int_equal(shipped.drift_consecutive, def.drift_consecutive);
    assert_int_equal(shipped.cont_dejitter, def.cont_dejitter);
    assert_true(shipped.cont_pair_spacing_ms == def.cont_pair_spacing_ms);
}

/* [continuous] dejitter (issue 13, the clock fit of timesync.h): default on, a boolean. */
static void test_continuous_dejitter(void **state)
{
    (void)state;
    config def;
    config_default(&def);
    assert_int_equal(def.cont_dejitter, 1);
    assert_int_equal(parse("[continuous]\ndejitter = false\n"), 0);
    assert_int_equal(cfg.cont_dejitter, 0);
    assert_int_equal(parse("[continuous]\ndejitter = true\n"), 0);
    assert_int_equal(cfg.cont_dejitter, 1);
    assert_int_equal(parse("[continuous]\n\ndejitter = maybe\n"), -1);
    expect_error(3, "not a boolean");
}

/* [continuous] pair_spacing_ms: default auto (the residuals' autocorrelation chooses), or a
 * number of ms in [0, 10000]. */
static void test_continuous_spacing(void **state)
{
    (void)state;
    config def;
    config_default(&def);
    assert_true(def.cont_pair_spacing_ms == AXYB_STREAM_SPACING_AUTO);
    assert_int_equal(parse("[continuous]\npair_spacing_ms = 12.5\n"), 0);
    assert_true(cfg.cont_pair_spacing_ms == 12.5);
    assert_int_equal(parse("[continuous]\npair_spacing_ms = auto\n"), 0);
    assert_true(cfg.cont_pair_spacing_ms == AXYB_STREAM_SPACING_AUTO);
    assert_int_equal(parse("[continuous]\npair_spacing_ms = -3\n"), -1);
    expect_error(2, "pair_spacing_ms");
}

/* [drift] (issue 12): the keys, their defaults and their errors with lines. */
static void test_drift_keys(void **state)
{
    (void)state;
    config def;
    config_default(&def);
    assert_int_equal(def.drift_enabled, 1);
    assert_near(def.drift_alpha, 0.001, 0);
    assert_int_equal(def.drift_consecutive, 2);
    assert_int_equal(parse("[drift]\nenabled = false\nalpha = 0.05\nconsecutive = 3\n"), 0);
    assert_int_equal(cfg.drift_enabled, 0);
    assert_near(cfg.drift_alpha, 0.05, 0);
    assert_int_equal(cfg.drift_consecutive, 3);
    assert_int_equal(parse("[drift]\nalpha = 0\nconsecutive = 0\nlevel = 1\nenabled = 2\n"), -1);
    expect_error(2, "out of range");
    expect_error(3, "out of range");
    expect_error(4, "unknown key 'level' in [drift]");
    expect_error(5, "not a boolean");
}

static void test_all_keys(void **state)
{
    (void)state;
    const char *text = "[lcm]\n"
                       "url = udpm://239.255.76.67:7801?ttl=0\n"
                       "calibration_channel = CAL\n"
                       "status_channel = ST\n"
                       "batch_ms = 2.5\n"
                       "[tracker]\n"
                       "source = lcm\n"
                       "channel = TR\n"
                       "target_id = tool1\n"
                       "[joints]\n"
                       "channel = JS\n"
                       "robot_id = r1\n"
                       "[robot]\n"
                       "model = puma560\n"
                       "[station]\n"
                       "settle_time = 0.5\n"
                       "joint_still_deg = 0.02\n"
                       "spread_pos = 0.3\n"
                       "spread_rot_deg = 0.05\n"
                       "min_samples = 7\n"
                       "max_dropout = 0.1\n"
                       "max_latency = 0.2\n"
                       "max_future = 2\n"
                       "auto_detect = no\n"
                       "[solve]\n"
                       "method = zhuang\n"
                       "min_pairs = 4\n"
                       "max_pairs = 50\n"
                       "sigma_rot_deg = 0.01\n"
                       "sigma_pos = 0.1\n"
                       "robust = off\n"
                       "[commands]\n"
                       "enabled = true\n"
                       "channel = CMD\n"
                       "key_file = /etc/axyb/command.key\n"
                       "[state]\n"
                       "directory = /tmp/x\n";
    assert_int_equal(parse(text), 0);
    assert_string_equal(cfg.lcm_url, "udpm://239.255.76.67:7801?ttl=0");
    assert_string_equal(cfg.calibration_channel, "CAL");
    assert_string_equal(cfg.status_channel, "ST");
    assert_near(cfg.batch_ms, 2.5, 0);
    assert_string_equal(cfg.tracker.channel, "TR");
    assert_string_equal(cfg.tracker.id, "tool1");
    assert_string_equal(cfg.joints.channel, "JS");
    assert_string_equal(cfg.joints.id, "r1");
    assert_near(cfg.settle_time, 0.5, 0);
    assert_near(cfg.joint_still_deg, 0.02, 0);
    assert_near(cfg.spread_pos, 0.3, 0);
    assert_near(cfg.spread_rot_deg, 0.05, 0);
    assert_int_equal(cfg.min_samples, 7);
    assert_near(cfg.max_dropout, 0.1, 0);
    assert_near(cfg.max_latency, 0.2, 0);
    assert_near(cfg.max_future, 2, 0);
    assert_int_equal(cfg.auto_detect, 0);
    assert_string_equal(cfg.method, "zhuang");
    assert_int_equal(cfg.min_pairs, 4);
    assert_int_equal(cfg.max_pairs, 50);
    assert_near(cfg.sigma_rot_deg, 0.01, 0);
    assert_near(cfg.sigma_pos, 0.1, 0);
    assert_int_equal(cfg.robust, 0);
    assert_int_equal(cfg.commands_enabled, 1);
    assert_string_equal(cfg.command_channel, "CMD");
    assert_string_equal(cfg.state_directory, "/tmp/x");
}

static void test_errors_with_lines(void **state)
{
    (void)state;
    const char *text = "stray = 1\n"               /* 1 */
                       "[lcm]\n"                   /* 2 */
                       "foo = 1\n"                 /* 3 */
                       "[bogus]\n"                 /* 4 */
                       "x = 1\n"                   /* 5: in an unknown section: not again */
                       "[station]\n"               /* 6 */
                       "settle_time = abc\n"       /* 7 */
                       "min_samples = 0\n"         /* 8 */
                       "max_dropout = 1.5\n"       /* 9 */
                       "auto_detect = maybe\n"     /* 10 */
                       "settle_time = 2\n"         /* 11: duplicate */
                       "this line is not ini\n"    /* 12 */
                       "[solve]\n"                 /* 13 */
                       "method = newton\n"         /* 14 */
                       "min_pairs = 2.5\n"         /* 15 */
                       "[joints]\n"                /* 16 */
                       "baud = 115200\n"           /* 17: lcm source takes no driver keys */
                       "channel = has space\n"     /* 18 */
                       "[tracker]\n"               /* 19 */
                       "source = carrier-pigeon\n" /* 20 */
                       "[commands]\n"              /* 21 */
                       "enabled = 2\n"             /* 22 */
                       "[robot]\n"                 /* 23 */
                       "model = kuka-mystery\n"    /* 24 */
                       "[state]\n"                 /* 25 */
                       "directory =\n"             /* 26 */
                       "[unterminated\n";          /* 27 */
    assert_int_equal(parse(text), -1);
    expect_error(1, "outside any section");
    expect_error(3, "unknown key 'foo' in [lcm]");
    expect_error(4, "unknown section [bogus]");
    expect_error(7, "'abc' is not a number");
    expect_error(8, "out of range");
    expect_error(9, "out of range");
    expect_error(10, "not a boolean");
    expect_error(11, "duplicate key 'settle_time'");
    expect_error(12, "syntax error");
    expect_error(14, "'newton' is not one of");
    expect_error(15, "not an integer");
    expect_error(17, "unknown key 'baud' in [joints]");
    expect_error(18, "spaces");
    expect_error(20, "'carrier-pigeon' is not an input");
    expect_error(22, "not a boolean");
    expect_error(24, "model:");
    expect_error(26, "empty value");
    /* The errors come sorted by line and nothing is reported for line 5. */
    for (int i = 1; i < errs.count; i++)
        assert_true(errs.items[i - 1].line <= errs.items[i].line);
    for (int i = 0; i < errs.count; i++)
        assert_int_not_equal(errs.items[i].line, 5);
}

static void test_syntax_errors_each_line(void **state)
{
    (void)state;
    /* inih stops reporting after the first syntax error; ours are all line-exact. */
    assert_int_equal(parse("[lcm]\nurl = a\n[station\n"), -1);
    expect_error(3, "syntax error");
    char longline[400];
    memset(longline, 'x', sizeof longline);
    memcpy(longline, "[lcm]\nurl = ", 12);
    longline[sizeof longline - 2] = '\n';
    longline[sizeof longline - 1] = '\0';
    assert_int_equal(parse(longline), -1);
    expect_error(2, "line too long");
}

/* Regressions found by fuzz_config (tests/fuzz/corpus/fuzz_config/regress-*). */
static void test_fuzz_regressions(void **state)
{
    (void)state;
    /* "= value": an empty key reached a driver as option "". */
    assert_int_equal(parse("[tracker]\nsource = lcm\n= x\n"), -1);
    expect_error(3, "empty key in [tracker]");
    static const char crash[] = "[tracker]\nsource\0= ndi\ndevice = 1\nbaud = 1152stateoints] "
                                "ef\n=$fa%e } can0\n";
    assert_int_equal(config_parse(crash, sizeof crash - 1, &cfg, &errs), -1);
    expect_error(5, "empty key");
}

static void test_driver_options_passed_through(void **state)
{
    (void)state;
    /* Whether a driver is built in depends on the tree; use any tracker driver the table has. */
    const driver_type *t = NULL;
    for (size_t i = 0; driver_at(i) != NULL; i++)
        if (driver_at(i)->kind == DRIVER_TRACKER)
            t = driver_at(i);
    if (t == NULL)
        skip();
    char text[512];
    snprintf(text, sizeof text,
             "[tracker]\n"
             "source = %s\n"
             "device = /dev/ttyUSB0\n"
             "rate_hz = 60\n"
             "target_id = 01\n",
             t->name);
    assert_int_equal(parse(text), 0);
    driver_option o[8];
    size_t n = config_driver_options(&cfg.tracker, o, 8);
    assert_int_equal(n, 2);
    assert_string_equal(o[0].key, "device");
    assert_string_equal(o[0].value, "/dev/ttyUSB0");
    assert_int_equal(o[0].line, 3);
    assert_string_equal(o[1].key, "rate_hz");
    assert_int_equal(o[1].line, 4);
    assert_string_equal(cfg.tracker.id, "01");

    /* A tracker driver cannot feed the joints input. */
    snprintf(text, sizeof text, "[joints]\nsource = %s\n", t->name);
    assert_int_equal(parse(text), -1);
    expect_error(2, "does not produce joint samples");
}

static void write_file(const char *path, const char *text, int mode)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
    assert_int_equal(chmod(path, (mode_t)mode), 0);
}

/* [commands] enabled needs a key; key files are checked (mode, format) and named in errors. */
static void test_key_files(void **state)
{
    (void)state;
    assert_int_equal(parse("[commands]\n\nenabled = true\n"), -1);
    expect_error(3, "commands need [commands] key_file");
    assert_int_equal(parse("[commands]\nenabled = false\n"), 0);

    char dir[] = "/tmp/axybd-config-XXXXXX";
    assert_non_null(mkdtemp(dir));
    char path[256], key[256], bad[256];
    snprintf(path, sizeof path, "%s/a.conf", dir);
    snprintf(key, sizeof key, "%s/good.key", dir);
    snprintf(bad, sizeof bad, "%s/bad.key", dir);
    const char *hex = "00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff\n";
    write_file(key, hex, 0600);
    /* Relative to the config's directory; the same key for inputs and commands is allowed. */
    write_file(path,
               "[lcm]\nkey_file = good.key\n[commands]\nenabled = true\nkey_file = good.key\n",
               0644);
    assert_int_equal(config_load(path, &cfg, &errs), 0);
    assert_int_equal(cfg.lcm_key.id, cfg.command_key.id);
    assert_true(cfg.lcm_key.id != 0);
    assert_int_equal(cfg.lcm_key.key[1], 0x11);

    struct {
        const char *text;
        int mode;
        const char *needle;
    } cases[] = {
        {"00112233\n", 0600, "expected one line of 64 hexadecimal digits"},
        {"zz112233445566778899aabbccddeeff00112233445566778899aabbccddeeff\n", 0600, "hexadecimal"},
        {"00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff00\n", 0600, "64"},
        {"00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff\nmore\n", 0600, "64"},
        {"00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff\n", 0640,
         "gives the group or others access"},
        {"00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff\n", 0604,
         "gives the group or others access"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        write_file(bad, cases[i].text, cases[i].mode);
        write_file(path, "[commands]\nenabled = true\n\nkey_file = bad.key\n", 0644);
        assert_int_equal(config_load(path, &cfg, &errs), -1);
        expect_error(4, cases[i].needle);
        expect_error(4, bad); /* the file is named */
        write_file(path, "[lcm]\nkey_file = bad.key\n", 0644);
        assert_int_equal(config_load(path, &cfg, &errs), -1);
        expect_error(2, bad);
    }
    write_file(path, "[lcm]\nkey_file = /nonexistent/k\n", 0644);
    assert_int_equal(config_load(path, &cfg, &errs), -1);
    expect_error(2, "/nonexistent/k: No such file");
    unlink(bad);
    unlink(key);
    unlink(path);
    rmdir(dir);
}

static void test_model_file(void **state)
{
    (void)state;
    char dir[] = "/tmp/axybd-config-XXXXXX";
    assert_non_null(mkdtemp(dir));
    char path[256], model[256];
    snprintf(model, sizeof model, "%s/bad-model.ini", dir);
    FILE *f = fopen(model, "w");
    assert_non_null(f);
    fputs("this is not a model\n", f);
    fclose(f);
    snprintf(path, sizeof path, "%s/a.conf", dir);
    f = fopen(path, "w");
    assert_non_null(f);
    fputs("[robot]\nmodel_file = bad-model.ini\n", f);
    fclose(f);
    assert_int_equal(config_load(path, &cfg, &errs), -1);
    expect_error(2, "bad-model.ini:");

    f = fopen(path, "w");
    fputs("[robot]\nmodel_file = missing.ini\n", f);
    fclose(f);
    assert_int_equal(config_load(path, &cfg, &errs), -1);
    expect_error(2, "missing.ini");

    f = fopen(path, "w");
    fputs("[robot]\nmodel = puma560\nmodel_file = x.ini\n", f);
    fclose(f);
    assert_int_equal(config_load(path, &cfg, &errs), -1);
    expect_error(3, "either model or model_file");

    assert_int_equal(config_load("/nonexistent/axybd.conf", &cfg, &errs), -1);
    assert_int_equal(errs.items[0].line, 0);
    assert_non_null(strstr(errs.items[0].message, "cannot open"));
    unlink(model);
    unlink(path);
    rmdir(dir);
}

/* [solve] kinematics and kinematics_min_pairs (issue 14): defaults, values, errors with lines. */
static void test_kinematics_keys(void **state)
{
    (void)state;
    assert_int_equal(parse(""), 0);
    assert_int_equal(cfg.kinematics, 0);
    assert_int_equal(cfg.kinematics_min_pairs, 40);
    assert_int_equal(parse("[solve]\nkinematics = true\nkinematics_min_pairs = 60\n"), 0);
    assert_int_equal(cfg.kinematics, 1);
    assert_int_equal(cfg.kinematics_min_pairs, 60);
    assert_int_equal(parse("[solve]\nkinematics = maybe\n"), -1);
    expect_error(2, "kinematics");
    assert_int_equal(parse("[solve]\n\nkinematics_min_pairs = 5\n"), -1);
    expect_error(3, "kinematics_min_pairs: 5 is out of range [10, 100000]");
    assert_int_equal(parse("[solve]\nkinematics_min_pairs = forty\n"), -1);
    expect_error(2, "is not an integer");
    /* A threshold the store can never reach is an error at its line (only when it is on). */
    assert_int_equal(parse("[solve]\nmax_pairs = 30\nkinematics = on\nkinematics_min_pairs = 50\n"),
                     -1);
    expect_error(4, "exceeds [solve] max_pairs (30)");
    assert_int_equal(parse("[solve]\nmax_pairs = 30\nkinematics_min_pairs = 50\n"), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_kinematics_keys),
        cmocka_unit_test(test_max_age),
        cmocka_unit_test(test_defaults_and_shipped_file),
        cmocka_unit_test(test_drift_keys),
        cmocka_unit_test(test_continuous_dejitter),
        cmocka_unit_test(test_continuous_spacing),
        cmocka_unit_test(test_batch_ms_range),
        cmocka_unit_test(test_flood_keys_and_url),
        cmocka_unit_test(test_all_keys),
        cmocka_unit_test(test_errors_with_lines),
        cmocka_unit_test(test_syntax_errors_each_line),
        cmocka_unit_test(test_fuzz_regressions),
        cmocka_unit_test(test_driver_options_passed_through),
        cmocka_unit_test(test_model_file),
        cmocka_unit_test(test_key_files),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
