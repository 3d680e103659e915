/* axyb-command — sends one signed command to axybd on LCM (axyb_command_t with its utime and a
 * MAC under the shared key, lcmtypes/axyb_auth.h), or writes a new random key file. */
#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <lcm/lcm.h>

#include "axyb/version.h"
#include "axyb_auth.h"
#include "axyb_command_t.h"

static void usage(FILE *f)
{
    fprintf(
        f, "Usage: axyb-command --key-file F [--lcm-url URL] [--channel C] COMMAND\n"
           "       axyb-command --new-key FILE\n"
           "Sends one command to axybd, signed with the key in F (axybd's [commands] key_file)\n"
           "and stamped with this host's clock: axybd obeys it within 5 s, once.\n"
           "\n"
           "COMMAND is one of:\n"
           "  capture     take a pair from the latest settle_time of data now\n"
           "  solve       solve and publish now (in [station] mode continuous or both the\n"
           "              continuous solve too, on its window, without waiting for\n"
           "              solve_interval_s)\n"
           "  reset       archive the pairs to $STATE_DIRECTORY/archive/pairs-<UTC time>.json\n"
           "              and start afresh\n"
           "  drop K      exclude pair K (0-based, as in pairs.json) from the solves; it is kept\n"
           "  undrop K    take pair K back into the solves\n"
           "  save        write pairs.json and calibration.json now\n"
           "\n"
           "  --key-file F    the shared key (one line of 64 hex digits, mode 0600)\n"
           "  --lcm-url URL   LCM URL (default: LCM_DEFAULT_URL, else LCM's default)\n"
           "  --channel C     the command channel (default AXYB_COMMAND)\n"
           "  --new-key FILE  write a new random key to FILE (mode 0600; an existing FILE is\n"
           "                  never overwritten) and exit\n"
           "  --help          this text\n"
           "  --version       the version\n"
           "\n"
           "axybd says in its log and in AXYB_STATUS (refused_commands, last_error) what it did\n"
           "with the command. Exit status: 0 sent (or key written), 1 on error, 2 on bad usage.\n");
}

__attribute__((format(printf, 1, 2))) static int bad_usage(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "axyb-command: ");
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fprintf(stderr, "\nTry 'axyb-command --help'.\n");
    return 2;
}

static int parse_index(const char *s, int32_t *out)
{
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (end == s || *end != '\0' || errno == ERANGE || v < 0 || v > INT32_MAX)
        return -1;
    *out = (int32_t)v;
    return 0;
}

int main(int argc, char **argv)
{
    const char *key_file = NULL, *url = NULL, *channel = "AXYB_COMMAND", *new_key = NULL;
    const char *words[3] = {0};
    int n_words = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int takes = strcmp(a, "--key-file") == 0 || strcmp(a, "--lcm-url") == 0 ||
                    strcmp(a, "--channel") == 0 || strcmp(a, "--new-key") == 0;
        if (strcmp(a, "--help") == 0) {
            usage(stdout);
            return 0;
        }
        if (strcmp(a, "--version") == 0) {
            printf("axyb-command " AXYB_VERSION_STRING "\n");
            return 0;
        }
        if (takes && i + 1 >= argc)
            return bad_usage("%s needs a value", a);
        if (strcmp(a, "--key-file") == 0)
            key_file = argv[++i];
        else if (strcmp(a, "--lcm-url") == 0)
            url = argv[++i];
        else if (strcmp(a, "--channel") == 0)
            channel = argv[++i];
        else if (strcmp(a, "--new-key") == 0)
            new_key = argv[++i];
        else if (a[0] == '-' && a[1] == '-')
            return bad_usage("unknown option '%s'", a);
        else if (n_words < 3)
            words[n_words++] = a;
        else
            return bad_usage("unexpected argument '%s'", a);
    }
    char err[512];
    if (new_key) {
        if (key_file || n_words > 0)
            return bad_usage("%s: --new-key takes no command and no --key-file", new_key);
        if (axyb_auth_key_create(new_key, err, sizeof err) != 0) {
            fprintf(stderr, "axyb-command: %s\n", err);
            return 1;
        }
        fprintf(stderr, "axyb-command: new key in %s (mode 0600)\n", new_key);
        return 0;
    }
    if (n_words == 0)
        return bad_usage("%s", "no command given");
    static const struct {
        const char *name;
        int8_t code;
        int takes_index;
    } cmds[] = {{"capture", AXYB_COMMAND_T_CAPTURE, 0}, {"solve", AXYB_COMMAND_T_SOLVE, 0},
                {"reset", AXYB_COMMAND_T_RESET, 0},     {"drop", AXYB_COMMAND_T_DROP_PAIR, 1},
                {"undrop", AXYB_COMMAND_T_UNDROP, 1},   {"save", AXYB_COMMAND_T_SAVE, 0}};
    axyb_command_t c;
    memset(&c, 0, sizeof c);
    size_t k = 0;
    while (k < sizeof cmds / sizeof cmds[0] && strcmp(cmds[k].name, words[0]) != 0)
        k++;
    if (k == sizeof cmds / sizeof cmds[0])
        return bad_usage("unknown command '%s'", words[0]);
    c.command = cmds[k].code;
    if (cmds[k].takes_index) {
        if (n_words != 2 || parse_index(words[1], &c.pair_index) != 0)
            return bad_usage("%s needs one pair index K (0, 1, ...)", words[0]);
    } else if (n_words != 1) {
        return bad_usage("%s takes no argument", words[0]);
    }
    if (!key_file)
        return bad_usage("%s: commands need --key-file F", words[0]);
    axyb_auth_key key;
    if (axyb_auth_key_load(key_file, &key, err, sizeof err) != 0) {
        fprintf(stderr, "axyb-command: %s\n", err);
        return 1;
    }
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    c.utime = (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
    if (axyb_auth_sign_command(&key, &c) != 0) {
        fprintf(stderr, "axyb-command: cannot encode the command\n");
        return 1;
    }
    lcm_t *lcm = lcm_create(url);
    if (!lcm) {
        fprintf(stderr, "axyb-command: cannot open LCM %s\n", url ? url : "(default URL)");
        return 1;
    }
    int rc = axyb_command_t_publish(lcm, channel, &c);
    lcm_destroy(lcm);
    if (rc != 0) {
        fprintf(stderr, "axyb-command: publishing on %s failed\n", channel);
        return 1;
    }
    return 0;
}
