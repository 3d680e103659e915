/* Commands to the real axybd over real LCM (issue 10, item 3): with [commands] enabled and its
 * key_file, unsigned, wrongly signed (another key; a forged MAC), stale, future and replayed
 * commands are refused, counted (status refused_commands) and logged; signed ones are obeyed,
 * and none destroys data: DROP_PAIR excludes a pair (kept in pairs.json) and UNDROP takes it
 * back, RESET archives the pairs first, and SAVE after RESET leaves the archive holding them.
 * RESET publishes fresh guidance (what the new collection needs from scratch, not the archived
 * pairs' prediction). axyb-command (the tool) sends one of them. */
#include <dirent.h>
#include <math.h>
#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cmocka.h>

#include "axyb_auth.h"
#include "axyb_command_t.h"
#include "axyb_guidance_t.h"
#include "harness.h"

#define PORT 7905

static char key_path[64], other_path[64];
static axyb_auth_key key, other;

static int64_t now_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

static void new_key(char *path, axyb_auth_key *k)
{
    strcpy(path, "/tmp/axybd-key-XXXXXX");
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    close(fd);
    unlink(path); /* axyb_auth_key_create never writes over a file */
    char err[256];
    assert_int_equal(axyb_auth_key_create(path, err, sizeof err), 0);
    assert_int_equal(axyb_auth_key_load(path, k, err, sizeof err), 0);
}

/* Encodes (signed with k unless NULL) into buf; returns the length. */
static int make(uint8_t *buf, const axyb_auth_key *k, int8_t cmd, int index, int64_t utime)
{
    axyb_command_t c;
    memset(&c, 0, sizeof c);
    c.utime = utime;
    c.command = cmd;
    c.pair_index = index;
    if (k)
        assert_int_equal(axyb_auth_sign_command(k, &c), 0);
    int n = axyb_command_t_encode(buf, 0, 256, &c);
    assert_true(n > 0);
    return n;
}

static void send_raw(harness *h, const uint8_t *buf, int n)
{
    assert_int_equal(lcm_publish(h->lcm, "AXYB_COMMAND", buf, (unsigned)n), 0);
    h_pump(h, 150);
}

static void send(harness *h, const axyb_auth_key *k, int8_t cmd, int index, int64_t utime)
{
    uint8_t buf[256];
    send_raw(h, buf, make(buf, k, cmd, index, utime));
}

static char *slurp(const char *path)
{
    FILE *f = fopen(path, "r");
    if (f == NULL)
        return NULL;
    static char buf[1 << 20];
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = '\0';
    return buf;
}

static int count(const char *text, const char *needle)
{
    int n = 0;
    for (const char *p = text; p && (p = strstr(p, needle)) != NULL; p++)
        n++;
    return n;
}

static int pairs_in(const harness *h, const char *name)
{
    char path[512];
    snprintf(path, sizeof path, "%s/%s", h->state, name);
    char *t = slurp(path);
    return t ? count(t, "\"t_start\"") : -1;
}

/* The archive's files: how many, and the pairs in the one file there is. */
static int archive(const harness *h, int *pairs)
{
    char dir[256];
    snprintf(dir, sizeof dir, "%s/archive", h->state);
    DIR *d = opendir(dir);
    if (d == NULL)
        return 0;
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (strncmp(e->d_name, "pairs-", 6) != 0)
            continue;
        n++;
        char path[600];
        snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
        char *t = slurp(path);
        *pairs = t ? count(t, "\"t_start\"") : -1;
        assert_non_null(strstr(t, "\"format\": \"axybd-pairs\""));
    }
    closedir(d);
    return n;
}

/* The guidance messages seen: how many, and the last one's figures. */
typedef struct guidance_seen {
    int n, pairs, stations_needed;
    char text[256];
} guidance_seen;

static void on_guidance(const lcm_recv_buf_t *rb, const char *ch, const axyb_guidance_t *m,
                        void *user)
{
    (void)rb;
    (void)ch;
    guidance_seen *g = user;
    g->n++;
    g->pairs = m->pairs;
    g->stations_needed = m->stations_needed;
    snprintf(g->text, sizeof g->text, "%s", m->text);
}

/* Pumps until a calibration has come since h->calibrations was zeroed (the machine may be slow). */
static void wait_calibration(harness *h, int timeout_ms)
{
    for (int t = 0; t < timeout_ms && h->calibrations == 0; t += 50)
        h_pump(h, 50);
}

static void status_now(harness *h)
{
    assert_int_equal(h_wait_status(h, 3000), 0);
}

static void test_commands(void **state)
{
    (void)state;
    new_key(key_path, &key);
    new_key(other_path, &other);
    char extra[256];
    snprintf(extra, sizeof extra, "[commands]\nenabled = true\nkey_file = %s\n", key_path);
    harness h;
    h_init(&h, PORT, extra);
    guidance_seen gs;
    memset(&gs, 0, sizeof gs);
    axyb_guidance_t_subscription_t *gsub =
        axyb_guidance_t_subscribe(h.lcm, "AXYB_GUIDANCE", on_guidance, &gs);
    h_spawn(&h, NULL);
    assert_int_equal(h_wait_status(&h, 5000), 0);
    for (int k = 0; k < 4; k++)
        h_station(&h, k, 0.6, 0.3, 200);
    assert_int_equal(h_wait_pairs(&h, 4, 5000), 0);
    h_pump(&h, 300);
    assert_int_equal(h.calibration->num_pairs, 4);

    /* Refused: unsigned, another key, a forged MAC under our key id, stale, from the future. */
    send(&h, NULL, AXYB_COMMAND_T_RESET, 0, now_us());
    send(&h, &other, AXYB_COMMAND_T_RESET, 0, now_us());
    uint8_t buf[256];
    int n = make(buf, &key, AXYB_COMMAND_T_RESET, 0, now_us());
    buf[n - 1] ^= 1;
    send_raw(&h, buf, n);
    send(&h, &key, AXYB_COMMAND_T_RESET, 0, now_us() - 6000000);
    send(&h, &key, AXYB_COMMAND_T_DROP_PAIR, 0, now_us() + 6000000);
    status_now(&h);
    assert_int_equal(h.status->refused_commands, 5);
    assert_int_equal(h.status->pairs, 4);
    assert_int_equal(h.status->excluded_pairs, 0);
    assert_int_equal(pairs_in(&h, "pairs.json"), 4);
    assert_non_null(strstr(h.status->last_error, "command refused"));
    char *log = slurp(h.log);
    assert_non_null(strstr(log, "command refused: unsigned"));

    /* DROP_PAIR 1, signed: excluded from the solve, kept in pairs.json. */
    h.calibrations = 0;
    n = make(buf, &key, AXYB_COMMAND_T_DROP_PAIR, 1, now_us());
    send_raw(&h, buf, n);
    wait_calibration(&h, 5000);
    assert_true(h.calibrations >= 1);
    assert_int_equal(h.calibration->num_pairs, 3);
    status_now(&h);
    assert_int_equal(h.status->pairs, 4);
    assert_int_equal(h.status->excluded_pairs, 1);
    assert_int_equal(pairs_in(&h, "pairs.json"), 4);
    char pj[256];
    snprintf(pj, sizeof pj, "%s/pairs.json", h.state);
    assert_int_equal(count(slurp(pj), "\"excluded\": true"), 1);
    /* The same datagram again: a replay. */
    send_raw(&h, buf, n);
    status_now(&h);
    assert_int_equal(h.status->refused_commands, 6);
    assert_non_null(strstr(h.status->last_error, "replayed"));

    /* UNDROP 1 with the tool: back in the solve. */
    h.calibrations = 0;
    char cmd[512];
    snprintf(cmd, sizeof cmd, "%s/tools/command/axyb-command --key-file %s --lcm-url '%s' undrop 1",
             AXYB_BINARY_DIR, key_path, h.url);
    assert_int_equal(system(cmd), 0);
    wait_calibration(&h, 5000);
    assert_true(h.calibrations >= 1);
    assert_int_equal(h.calibration->num_pairs, 4);
    status_now(&h);
    assert_int_equal(h.status->excluded_pairs, 0);
    assert_int_equal(count(slurp(pj), "\"excluded\": true"), 0);

    /* RESET archives the 4 pairs first; SAVE, twice, cannot lose them. */
    printf("guidance before reset: %d messages, %d pairs: %s\n", gs.n, gs.pairs, gs.text);
    assert_true(gs.n > 0 &&
                gs.pairs == 4); /* the guidance of the 4 pairs (zhuang: no prediction) */
    int guidance_before = gs.n;
    send(&h, &key, AXYB_COMMAND_T_RESET, 0, now_us());
    status_now(&h);
    assert_int_equal(h.status->pairs, 0);
    /* Fresh guidance: from no pairs, as at a first start. */
    printf("guidance after reset: %d pairs, %d stations needed: %s\n", gs.pairs, gs.stations_needed,
           gs.text);
    assert_true(gs.n > guidance_before);
    assert_int_equal(gs.pairs, 0);
    assert_int_equal(gs.stations_needed, 3);
    assert_non_null(strstr(gs.text, "need 3 more stations"));
    int archived = -1;
    assert_int_equal(archive(&h, &archived), 1);
    assert_int_equal(archived, 4);
    /* The archived pairs are not left as pairs.json.bak either: a corrupt pairs.json would fall
     * back to it at the next start and bring them back into the solves. */
    assert_int_equal(pairs_in(&h, "pairs.json.bak"), -1);
    send(&h, &key, AXYB_COMMAND_T_SAVE, 0, now_us());
    send(&h, &key, AXYB_COMMAND_T_SAVE, 0, now_us() + 1);
    status_now(&h);
    assert_int_equal(pairs_in(&h, "pairs.json"), 0);
    assert_int_equal(archive(&h, &archived), 1);
    assert_int_equal(archived, 4);
    assert_int_equal(h.status->refused_commands, 6);
    log = slurp(h.log);
    assert_non_null(strstr(log, "4 pairs archived as "));
    /* The next station is guided from one pair, not from the archived solve. */
    h_station(&h, 5, 0.6, 0.3, 200);
    assert_int_equal(h_wait_pairs(&h, 1, 5000), 0);
    for (int t = 0; t < 5000 && gs.pairs != 1; t += 50)
        h_pump(&h, 50);
    assert_int_equal(gs.pairs, 1);
    assert_int_equal(gs.stations_needed, 2);

    /* A command obeyed, axybd restarted, the same datagram again within 5 s: refused (the
     * replay memory is gone with the process, the start time is not). */
    n = make(buf, &key, AXYB_COMMAND_T_SAVE, 0, now_us());
    send_raw(&h, buf, n);
    int st = h_stop(&h, SIGTERM);
    assert_true(WIFEXITED(st) && WEXITSTATUS(st) == 0);
    axyb_daemon_status_t_destroy(h.status);
    h.status = NULL;
    /* Without pairs a restored calibration.json is published with no residuals, and lcm-gen
     * 1.3.1's _copy (the harness keeps one) memcpy's empty arrays from NULL, which UBSan stops. */
    char cal[256];
    snprintf(cal, sizeof cal, "%s/calibration.json", h.state);
    unlink(cal);
    h_spawn(&h, NULL);
    assert_int_equal(h_wait_status(&h, 8000), 0);
    send_raw(&h, buf, n);
    status_now(&h);
    assert_int_equal(h.status->refused_commands, 1);
    assert_non_null(strstr(h.status->last_error, "before this axybd started"));

    st = h_stop(&h, SIGTERM);
    assert_true(WIFEXITED(st) && WEXITSTATUS(st) == 0);
    axyb_guidance_t_unsubscribe(h.lcm, gsub);
    h_cleanup(&h);
    unlink(key_path);
    unlink(other_path);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_commands)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
