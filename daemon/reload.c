/* axybd — the state directory, the state restored from it at start, and the reload on SIGHUP. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "axyb/formats.h"
#include "axybd_internal.h"

void reload_log_config_errors(const char *path, const config_errors *errs)
{
    for (int i = 0; i < errs->count; i++) {
        if (errs->items[i].line > 0)
            daemon_log("%s:%d: %s", path, errs->items[i].line, errs->items[i].message);
        else
            daemon_log("%s: %s", path, errs->items[i].message);
    }
    if (errs->truncated)
        daemon_log("%s: more errors not shown", path);
}

void reload_state_dir(axybd *d)
{
    /* systemd may list several directories separated by ':'; ours is the first. */
    const char *env = getenv("STATE_DIRECTORY");
    if (env != NULL && env[0] != '\0') {
        size_t n = strcspn(env, ":");
        snprintf(d->state_dir, sizeof d->state_dir, "%.*s", (int)n, env);
    } else {
        snprintf(d->state_dir, sizeof d->state_dir, "%s", d->cfg.state_directory);
    }
}

/* The one calibration-restore path: calibration.json into the policy, as the poses that a solve
 * not (yet) possible or failed falls back to. At start (at_start), a file that cannot be read
 * stops the start (-1: its first save would replace a file it never read) and a corrupt one is
 * kept aside under a new name (last_error says so) and the start goes on; on a reload the start
 * has judged the file already, and a file that does not parse leaves the policy unrestored. */
static int restore_calibration(axybd *d, int at_start)
{
    char msg[1024];
    size_t len;
    char *json = store_read_file(d->state_dir, "calibration.json", &len, msg, sizeof msg);
    if (json == NULL) {
        if (msg[0] && at_start) {
            daemon_log("state: %s", msg);
            daemon_log("state directory %s cannot be read: not starting (nothing was changed)",
                       d->state_dir);
            return -1;
        }
        return 0; /* no calibration.json yet (or, on a reload, unreadable: nothing to restore) */
    }
    int rc = 0;
    axyb_transform tool, base;
    axyb_error e;
    if (axyb_calibration_parse(json, len, &tool, &base, &e) == AXYB_OK) {
        policy_restore(d->pol, &tool, &base);
        if (at_start) /* on a reload the watch's state in memory is the current one */
            drift_restore(d, json, len);
    } else if (at_start) {
        char kept[64], kmsg[512];
        if (store_keep_corrupt(d->state_dir, "calibration.json", kept, sizeof kept, kmsg,
                               sizeof kmsg) != 0) {
            daemon_log("state: %s/calibration.json:%d: %s; %s: not starting", d->state_dir, e.line,
                       e.message, kmsg);
            rc = -1;
        } else {
            daemon_set_error(d, "state: %s/calibration.json:%d: %s; kept as %s", d->state_dir,
                             e.line, e.message, kept);
        }
    }
    free(json);
    return rc;
}

/* 0, or -1 when the state cannot be read at all (permissions, I/O): then the daemon must not
 * start, since its first save would replace files it never read. A corrupt file is kept aside
 * under a new name and the start goes on. */
int reload_restore(axybd *d)
{
    char msg[1024];
    int rc = store_load(d->store, msg, sizeof msg);
    if (rc == -2) {
        daemon_log("state: %s", msg);
        daemon_log("state directory %s cannot be read: not starting (nothing was changed; fix its "
                   "permissions and start again)",
                   d->state_dir);
        return -1;
    }
    if (rc != 0)
        daemon_set_error(d, "state: %s", msg);
    daemon_log("state directory %s: %d pairs loaded", d->state_dir, store_count(d->store));
    if (restore_calibration(d, 1) != 0)
        return -1; /* said why */
    if (drift_restore_pending(d) != 0) {
        daemon_log("state directory %s cannot be read: not starting (nothing was changed)",
                   d->state_dir);
        return -1;
    }
    return 0;
}

void reload_apply(axybd *d)
{
    config_errors *errs = malloc(sizeof *errs);
    config *nc = malloc(sizeof *nc);
    if (errs == NULL || nc == NULL) {
        daemon_set_error(d, "reload: out of memory");
        free(errs);
        free(nc);
        return;
    }
    notify_send(d->nt, "RELOADING=1");
    if (config_load(d->config_path, nc, errs) != 0) {
        reload_log_config_errors(d->config_path, errs);
        daemon_set_error(d, "reload: %s has errors; keeping the running configuration",
                         d->config_path);
    } else {
        char err[512];
        policy *np = policy_create();
        guidance *ng = guidance_create();
        if (np == NULL || ng == NULL || policy_configure(np, nc, err, sizeof err) != 0 ||
            guidance_configure(ng, nc, err, sizeof err) != 0) {
            daemon_set_error(d, "reload: %s", np && ng ? err : "out of memory");
            policy_destroy(np);
            guidance_destroy(ng);
        } else {
            policy_destroy(d->pol);
            d->pol = np;
            guidance_destroy(d->gd);
            d->gd = ng;
            if (strcmp(nc->state_directory, d->cfg.state_directory) != 0 &&
                getenv("STATE_DIRECTORY") == NULL)
                daemon_log("reload: [state] directory change takes effect at the next start");
            snprintf(nc->state_directory, sizeof nc->state_directory, "%s", d->cfg.state_directory);
            lcmlink_close(d);
            int old_joints = d->cfg.model.joints;
            d->cfg = *nc;
            /* The station in progress (its samples, a still period, a window waiting for the
             * tracker) survives a reload that leaves the station thresholds and the robot's
             * joint count alone; otherwise it is judged by other rules or other joints, and
             * starts afresh. */
            station_params sp, old;
            daemon_station_params(&d->cfg, &sp);
            station_get_params(d->st, &old);
            if (!station_params_equal(&sp, &old) || old_joints != d->cfg.model.joints) {
                station *ns = station_create(&sp);
                if (ns != NULL) {
                    station_destroy(d->st);
                    d->st = ns;
                    daemon_log("reload: station thresholds or joint count changed: the station in "
                               "progress starts afresh");
                }
            }
            store_set_max(d->store, d->cfg.max_pairs);
            d->last_error[0] = '\0';
            daemon_continuous_setup(d);
            if (lcmlink_open(d) != 0) {
                d->running = 0;
                d->exit_code = 1;
            }
            daemon_log("reload: %s applied; %d pairs kept", d->config_path, store_count(d->store));
            /* Keep the restored calibration's poses unless the kept pairs solve again. */
            restore_calibration(d, 0);
            if (store_count(d->store) > 0 && d->running)
                daemon_solve(d, 0);
            else if (d->running)
                daemon_guide(d); /* the new [guidance] at once */
        }
    }
    notify_send(d->nt, "READY=1");
    free(errs);
    free(nc);
}
