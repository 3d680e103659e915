/* axybd — the drift watch (see drift.h). */
#include "drift.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <jansson.h>

#include "axyb/drift.h"
#include "axybd_internal.h"

/* A_i from the averaged tracker pose, B_i = FK(q_i) (eq. 4), as policy.c forms them - with the
 * calibrated geometry when the calibration is a kinematic one ([solve] kinematics): its BASE and
 * TOOL belong to that model, and against the nominal FK a steady cell would look moved by the
 * robot's own geometry error (~1 mm). */
static int pair_of(const axybd *d, const policy_result *r, const station_pair *sp, axyb_pair *out,
                   axyb_error *e)
{
    memset(out, 0, sizeof *out);
    const axyb_quat q = {sp->orientation[0], sp->orientation[1], sp->orientation[2],
                         sp->orientation[3]};
    if (axyb_transform_from_quat(&q, sp->position, AXYB_QUAT_TOL, &out->A, e) != AXYB_OK)
        return -1;
    const axyb_robot_model *model = r->kin != NULL ? &r->kin->model : &d->cfg.model;
    return axyb_fk(model, sp->q, (size_t)sp->num_joints, &out->B, e) == AXYB_OK ? 0 : -1;
}

/* The test's options: the noise is the solve's; when it was estimated, from good_m pairs less
 * the outliers, each of its two components has a redundancy of about 3 m - 6 (axyb/drift.h). */
static void options_of(const axybd *d, const policy_result *r, axyb_drift_options *o)
{
    memset(o, 0, sizeof *o);
    o->alpha = d->cfg.drift_alpha;
    int known = d->cfg.sigma_rot_deg > 0 && d->cfg.sigma_pos > 0;
    int used = (int)r->good_m - r->good->outliers;
    /* A kinematic calibration also spent its identified geometry parameters (beyond the 12 of
     * BASE and TOOL) on the same residuals: about half of them from each component. */
    int geometry = r->kin != NULL ? (r->kin->identified - 12) / 2 : 0;
    int dof = 3 * used - 6 - geometry;
    o->noise_dof = known ? 0 : (dof > 1 ? dof : 1);
}

/* The last n pairs of the store back in (or out of) the solves. */
static void set_last_excluded(axybd *d, int n, int skip_last, int excluded)
{
    int count = store_count(d->store) - (skip_last ? 1 : 0);
    for (int i = count - n; i < count; i++)
        if (i >= 0)
            store_exclude(d->store, i, excluded);
}

/* Moves calibration.json next to the archived pairs (same stamp): link, never over a name, then
 * unlink. 0 when moved or there was none. */
static int archive_calibration(axybd *d, const char *pairs_path, char *moved, size_t moved_len)
{
    char src[4200];
    snprintf(src, sizeof src, "%s/calibration.json", d->state_dir);
    if (access(src, F_OK) != 0)
        return 0;
    const char *base = strrchr(pairs_path, '/');
    const char *stamp = base ? strstr(base, "pairs-") : NULL;
    if (stamp == NULL)
        return -1;
    snprintf(moved, moved_len, "%.*scalibration-%s", (int)(stamp - pairs_path), pairs_path,
             stamp + 6);
    if (link(src, moved) != 0 || unlink(src) != 0)
        return -1;
    return 0;
}

/* drift.json: a drift raised and not re-calibrated yet. calibration.json has gone to the
 * archive, and the pairs after the drift are too few for a solve: without this file a restart
 * would come back as a cell collecting its first pairs, the drift and its text forgotten, and
 * the re-calibration published without its note. Removed once calibration.json carries the
 * note (drift_on_saved), and by a RESET. */
#define PENDING "drift.json"

static void save_pending(axybd *d)
{
    json_t *root = json_pack("{s:s}", "drift", d->drift.text);
    char *out = root != NULL ? json_dumps(root, JSON_INDENT(2)) : NULL;
    json_decref(root);
    char msg[512] = "out of memory";
    if (out == NULL ||
        store_write_file(d->state_dir, PENDING, out, strlen(out), 0, msg, sizeof msg) != 0)
        daemon_log("drift: cannot save %s (%s): a restart before the re-calibration would not "
                   "know of the drift",
                   PENDING, msg);
    free(out);
}

static void remove_pending(axybd *d)
{
    char path[4200];
    snprintf(path, sizeof path, "%s/" PENDING, d->state_dir);
    if (unlink(path) != 0 && errno != ENOENT)
        daemon_log("drift: cannot remove %s: %s", path, strerror(errno));
}

static void raise_drift(axybd *d, const policy_result *r, const axyb_drift_options *o)
{
    drift_watch *w = &d->drift;
    int n = w->failures, count = store_count(d->store);
    station_pair *failing = calloc((size_t)n, sizeof *failing);
    axyb_pair *pairs = calloc((size_t)n, sizeof *pairs);
    if (failing == NULL || pairs == NULL) {
        free(failing);
        free(pairs);
        daemon_set_error(d, "drift: out of memory");
        return;
    }
    axyb_error e;
    for (int i = 0; i < n; i++) {
        failing[i] = *store_get(d->store, count - n + i);
        failing[i].excluded = 0;
        pair_of(d, r, &failing[i], &pairs[i], &e); /* tested already: it converts */
    }
    axyb_drift_explanation x;
    if (axyb_drift_explain(r->good, pairs, (size_t)n, o, &x, &e) != AXYB_OK)
        snprintf(x.summary, sizeof x.summary, "side unknown (%.200s)", e.message);
    free(pairs);
    snprintf(w->text, sizeof w->text, "%s; %d stations in a row failed the %g test", x.summary, n,
             o->alpha);
    w->alarms++;
    w->failures = 0;
    /* The pairs before the drift describe a cell that is gone: archived, never deleted. */
    char path[4608] = "", msg[512], cal[4700] = "";
    if (store_archive(d->store, path, sizeof path, msg, sizeof msg) != 0) {
        daemon_set_error(d,
                         "drift: %s; cannot archive the %d pairs (%s): they stay, the failing "
                         "ones excluded",
                         w->text, count, msg);
        w->active = 1;
        free(failing);
        return;
    }
    store_clear(d->store);
    for (int i = 0; i < n; i++)
        store_add(d->store, &failing[i]);
    free(failing);
    /* pairs.json at once, before calibration.json goes: a restart in between must find either
     * the old cell whole (its pairs and calibration) or the new one, never the archived pairs
     * without their calibration (they would be solved again, the old cell taken for the new). */
    /* drift.json before calibration.json goes: a stop between the two must not leave the cell
     * without both. Only once pairs.json holds the post-drift pairs: with the old ones a restart
     * would solve the old cell and call it the re-calibration. */
    if (store_save_restart(d->store, msg, sizeof msg) != 0)
        daemon_log("drift: saving the pairs after the drift: %s (retried at the next pair; a "
                   "restart before it forgets the drift)",
                   msg);
    else
        save_pending(d);
    if (archive_calibration(d, path, cal, sizeof cal) != 0)
        daemon_log("drift: cannot move calibration.json to the archive (%s): left in place",
                   strerror(errno));
    policy_forget(d->pol);
    w->active = 1;
    w->recalibration = 0;
    daemon_set_error(d,
                     "drift: %s; the %d pairs before it archived as %s%s%s; re-calibrating from "
                     "the stations after it",
                     w->text, count - n, path, cal[0] ? ", calibration.json as " : "", cal);
}

void drift_after_pair(axybd *d)
{
    drift_watch *w = &d->drift;
    policy_result r;
    policy_get_result(d->pol, &r);
    int count = store_count(d->store);
    if (!d->cfg.drift_enabled || !r.calibrated || r.restored || !r.good->has_covariance ||
        count == 0) {
        w->failures = 0;
        return;
    }
    const station_pair *sp = store_get(d->store, count - 1);
    axyb_pair p;
    axyb_error e;
    if (pair_of(d, &r, sp, &p, &e) != 0)
        return; /* the solve reports it */
    axyb_drift_options o;
    options_of(d, &r, &o);
    axyb_drift_test_result t;
    if (axyb_drift_test(r.good, &p, &o, &t, &e) != AXYB_OK) {
        daemon_log("drift: pair %d not tested: %s", count - 1, e.message);
        return;
    }
    double dr = sqrt(t.residual[0] * t.residual[0] + t.residual[1] * t.residual[1] +
                     t.residual[2] * t.residual[2]);
    double dp = sqrt(t.residual[3] * t.residual[3] + t.residual[4] * t.residual[4] +
                     t.residual[5] * t.residual[5]);
    if (!t.failed) {
        if (w->failures > 0) {
            daemon_log("drift: pair %d fits (statistic %.3g < %.3g); the %d failing before it "
                       "taken as chance, back in the solves",
                       count - 1, t.statistic, t.threshold, w->failures);
            set_last_excluded(d, w->failures, 1, 0);
        }
        w->failures = 0;
        return;
    }
    store_exclude(d->store, count - 1, 1);
    w->failures++;
    daemon_log("drift: pair %d fails the calibration's prediction: statistic %.4g > %.4g (alpha "
               "%g, p %.3g; residual %.4g mm, %.4g deg); %d of %d in a row, excluded from the "
               "solves",
               count - 1, t.statistic, t.threshold, o.alpha, t.p_value, dp, dr * 180 / M_PI,
               w->failures, d->cfg.drift_consecutive);
    if (w->failures >= d->cfg.drift_consecutive)
        raise_drift(d, &r, &o);
}

void drift_on_solved(axybd *d)
{
    drift_watch *w = &d->drift;
    if (!w->active)
        return;
    w->active = 0;
    w->recalibration = 1;
    daemon_log("drift: re-calibrated from %d pairs after the drift (%s)", store_count(d->store),
               w->text);
    if (strncmp(d->last_error, "drift: ", 7) == 0)
        d->last_error[0] = '\0';
}

char *drift_json(const axybd *d, char *json)
{
    if (json == NULL || !d->drift.recalibration)
        return json;
    /* Through jansson, as every other state file: the text is escaped by the library, and the
     * keys join the calibration's own object whatever its layout. */
    json_error_t jerr;
    json_t *root = json_loads(json, 0, &jerr);
    char *out = NULL;
    if (json_is_object(root) && json_object_set_new(root, "recalibration", json_true()) == 0 &&
        json_object_set_new(root, "drift", json_string(d->drift.text)) == 0)
        out = json_dumps(root, JSON_INDENT(2) | JSON_REAL_PRECISION(17));
    json_decref(root);
    if (out == NULL)
        return json; /* out of memory, or not an object: the calibration without the note */
    free(json);
    return out;
}

void drift_restore(axybd *d, const char *json, size_t len)
{
    json_error_t jerr;
    json_t *root = json_loadb(json, len, 0, &jerr);
    const json_t *text = json_object_get(root, "drift");
    if (json_is_true(json_object_get(root, "recalibration")) && json_is_string(text)) {
        d->drift.recalibration = 1;
        snprintf(d->drift.text, sizeof d->drift.text, "%s", json_string_value(text));
        daemon_log("state: calibration.json is a re-calibration after a drift (%s)", d->drift.text);
    }
    json_decref(root);
}

/* calibration.json without the re-calibration note (drift_json's keys), rewritten only when it
 * has one: after a RESET a restart must not bring the note back (drift_restore) before the
 * next solve rewrites the file. The calibration itself stays as it was. */
static void drop_note(axybd *d)
{
    char msg[512];
    size_t len;
    char *text = store_read_file(d->state_dir, "calibration.json", &len, msg, sizeof msg);
    if (text == NULL)
        return; /* none yet (or unreadable: the next save reports it) */
    json_error_t jerr;
    json_t *root = json_loadb(text, len, 0, &jerr);
    free(text);
    if (json_object_get(root, "recalibration") == NULL && json_object_get(root, "drift") == NULL) {
        json_decref(root);
        return;
    }
    json_object_del(root, "recalibration");
    json_object_del(root, "drift");
    char *out = json_dumps(root, JSON_INDENT(2) | JSON_REAL_PRECISION(17));
    json_decref(root);
    if (out == NULL ||
        store_write_file(d->state_dir, "calibration.json", out, strlen(out), 0, msg, sizeof msg))
        daemon_set_error(d, "reset: cannot drop the re-calibration note from calibration.json: %s",
                         out == NULL ? "out of memory" : msg);
    free(out);
}

int drift_restore_pending(axybd *d)
{
    char msg[512];
    size_t len;
    char *text = store_read_file(d->state_dir, PENDING, &len, msg, sizeof msg);
    if (text == NULL) {
        if (msg[0] == '\0')
            return 0; /* none: no drift was pending */
        daemon_log("state: %s", msg);
        return -1;
    }
    json_error_t jerr;
    json_t *root = json_loadb(text, len, 0, &jerr);
    free(text);
    const char *note = json_string_value(json_object_get(root, "drift"));
    if (note == NULL) {
        char kept[64], kmsg[512];
        if (store_keep_corrupt(d->state_dir, PENDING, kept, sizeof kept, kmsg, sizeof kmsg) != 0)
            snprintf(kept, sizeof kept, "in place (%.40s)", kmsg);
        daemon_set_error(d, "state: %s/%s:%d: %s; kept as %s", d->state_dir, PENDING,
                         root == NULL ? jerr.line : 1,
                         root == NULL ? jerr.text : "no \"drift\" string", kept);
        json_decref(root);
        return 0;
    }
    if (d->drift.recalibration && strcmp(note, d->drift.text) == 0) {
        /* calibration.json holds the re-calibration with this note: the file's job is done (a
         * stop came between the two writes). */
        json_decref(root);
        remove_pending(d);
        return 0;
    }
    /* The drift stands: no calibration until the post-drift pairs give one (a calibration.json
     * that could not be archived at the drift is the cell that is gone: not restored). */
    snprintf(d->drift.text, sizeof d->drift.text, "%s", note);
    json_decref(root);
    d->drift.active = 1;
    d->drift.recalibration = 0;
    policy_forget(d->pol);
    daemon_log("state: a drift was raised and not re-calibrated before the restart (%s)",
               d->drift.text);
    daemon_set_error(d,
                     "drift: %s (raised before the restart); re-calibrating from the stations "
                     "after it",
                     d->drift.text);
    return 0;
}

void drift_on_saved(axybd *d)
{
    if (d->drift.recalibration && !d->drift.active)
        remove_pending(d);
}

void drift_reset(axybd *d)
{
    drop_note(d);
    remove_pending(d);
    d->drift.failures = 0;
    d->drift.active = 0;
    d->drift.recalibration = 0;
    d->drift.text[0] = '\0';
}
