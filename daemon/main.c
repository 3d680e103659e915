/* axybd — the calibration daemon: command line. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "axyb/version.h"
#include "config.h"
#include "daemon.h"
#include "driver.h"
#include "guidance.h"
#include "policy.h"

static void usage(FILE *f)
{
    fprintf(f,
            "Usage: axybd --config FILE\n"
            "       axybd --check-config FILE\n"
            "\n"
            "The axyb calibration daemon: listens to a tracker and a robot's joints (LCM channels\n"
            "or hardware drivers), detects stations where the robot stands still, collects one\n"
            "averaged pair per station, solves A_i X = Y B_i and publishes TOOL (tool_in_flange)\n"
            "and BASE (base_in_world) on LCM; pairs and the calibration persist in the state\n"
            "directory ($STATE_DIRECTORY, else [state] directory). With [solve] kinematics = true\n"
            "it also calibrates the robot's geometry from kinematics_min_pairs pairs on and\n"
            "writes the calibrated model there (model.ini, model.urdf for a URDF robot).\n"
            "After each pair it publishes guidance ([guidance]: the predicted tool-point\n"
            "error, the next station to take) and, once calibrated, tests the station against\n"
            "the calibration ([drift]: a moved tracker, base or tool is named, the earlier\n"
            "pairs archived, the cell re-calibrated). With [station] mode = continuous or both\n"
            "it also calibrates from the robot's continuous motion, estimating the time\n"
            "offset between the tracker's and the joints' stamps (every solve_interval_s, or\n"
            "at once on a SOLVE command; samples of a second publisher on an input channel are\n"
            "set aside, counted, and no pair is taken from the times they touch).\n"
            "\n"
            "  --config FILE        run with this configuration (INI; see daemon/axybd.conf)\n"
            "  --check-config FILE  check FILE as the daemon does at start (keys, values, the\n"
            "                       LCM URL, the drivers' options, the robot model, the state\n"
            "                       directory, the guidance candidates file; no device is\n"
            "                       opened), print 'FILE:LINE: problem' per error and exit\n"
            "                       2, or print 'ok' and exit 0\n"
            "  --help               this text\n"
            "  --version            the version\n"
            "\n"
            "Signals: SIGTERM/SIGINT exit cleanly, SIGHUP reloads the configuration (collected\n"
            "pairs are kept, and the station in progress unless a [station] threshold or the\n"
            "robot's joint count changed). Built-in input drivers:");
    int any = 0;
    for (size_t i = 0; driver_at(i) != NULL; i++) {
        fprintf(f, " %s", driver_at(i)->name);
        any = 1;
    }
    fprintf(f, "%s (besides lcm).\n", any ? "" : " none");
}

static int check_config(const char *path)
{
    static config cfg; /* large; main's own storage, not shared */
    static config_errors errs;
    if (config_load(path, &cfg, &errs) != 0) {
        for (int i = 0; i < errs.count; i++) {
            if (errs.items[i].line > 0)
                printf("%s:%d: %s\n", path, errs.items[i].line, errs.items[i].message);
            else
                printf("%s: %s\n", path, errs.items[i].message);
        }
        if (errs.truncated)
            printf("%s: more errors not shown\n", path);
        return 2;
    }
    /* The rest of what the daemon checks at start (daemon_run) before it opens anything. */
    char err[512];
    policy *pol = policy_create();
    if (pol == NULL || policy_configure(pol, &cfg, err, sizeof err) != 0) {
        int line = pol ? policy_error_line(&cfg, err) : 0;
        if (line > 0)
            printf("%s:%d: %s\n", path, line, err);
        else
            printf("%s: %s\n", path, pol ? err : "out of memory");
        policy_destroy(pol);
        return 2;
    }
    policy_destroy(pol);
    /* [guidance]: the candidates file is read and checked against the model here (its errors
     * name it and its line). */
    guidance *gd = guidance_create();
    if (gd == NULL || guidance_configure(gd, &cfg, err, sizeof err) != 0) {
        printf("%s: %s\n", path, gd ? err : "out of memory");
        guidance_destroy(gd);
        return 2;
    }
    guidance_destroy(gd);
    const char *env = getenv("STATE_DIRECTORY");
    if (env != NULL && env[0] != '\0') {
        char dir[4096];
        snprintf(dir, sizeof dir, "%.*s", (int)strcspn(env, ":"), env);
        if (config_check_state_dir(dir, err, sizeof err) != 0) {
            printf("STATE_DIRECTORY: %s\n", err);
            return 2;
        }
    }
    printf("ok\n");
    return 0;
}

int main(int argc, char **argv)
{
    if (argc == 2 && strcmp(argv[1], "--version") == 0) {
        printf("axybd " AXYB_VERSION_STRING "\n");
        return 0;
    }
    if (argc == 2 && strcmp(argv[1], "--help") == 0) {
        usage(stdout);
        return 0;
    }
    if (argc == 3 && strcmp(argv[1], "--check-config") == 0)
        return check_config(argv[2]);
    if (argc == 3 && strcmp(argv[1], "--config") == 0)
        return daemon_run(argv[2]);
    usage(stderr);
    return 2;
}
