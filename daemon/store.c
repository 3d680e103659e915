/* axybd — pair store and state files (see store.h). JSON through jansson. */
#include "store.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <jansson.h>

#define PAIRS_FILE "pairs.json"
#define FORMAT     "axybd-pairs"

struct store {
    char dir[4096];
    int max;
    int count;
    station_pair *pairs; /* max entries */
};

store *store_create(const char *dir, int max_pairs)
{
    store *s = calloc(1, sizeof *s);
    if (s == NULL)
        return NULL;
    snprintf(s->dir, sizeof s->dir, "%s", dir);
    s->max = max_pairs > 0 ? max_pairs : 1;
    s->pairs = calloc((size_t)s->max, sizeof *s->pairs);
    if (s->pairs == NULL) {
        free(s);
        return NULL;
    }
    return s;
}

void store_destroy(store *s)
{
    if (s == NULL)
        return;
    free(s->pairs);
    free(s);
}

void store_set_max(store *s, int max_pairs)
{
    if (max_pairs < 1 || max_pairs == s->max)
        return;
    station_pair *np = calloc((size_t)max_pairs, sizeof *np);
    if (np == NULL)
        return; /* keep the old bound rather than lose pairs */
    int keep = s->count < max_pairs ? s->count : max_pairs;
    memcpy(np, s->pairs + (s->count - keep), (size_t)keep * sizeof *np);
    free(s->pairs);
    s->pairs = np;
    s->count = keep;
    s->max = max_pairs;
}

int store_add(store *s, const station_pair *p)
{
    int dropped = 0;
    if (s->count == s->max) {
        memmove(s->pairs, s->pairs + 1, (size_t)(s->count - 1) * sizeof *s->pairs);
        s->count--;
        dropped = 1;
    }
    s->pairs[s->count++] = *p;
    return dropped;
}

int store_exclude(store *s, int index, int excluded)
{
    if (index < 0 || index >= s->count)
        return -1;
    s->pairs[index].excluded = excluded != 0;
    return 0;
}

int store_excluded(const store *s)
{
    int n = 0;
    for (int i = 0; i < s->count; i++)
        n += s->pairs[i].excluded != 0;
    return n;
}

void store_clear(store *s)
{
    s->count = 0;
}
int store_count(const store *s)
{
    return s->count;
}
const station_pair *store_get(const store *s, int index)
{
    return index >= 0 && index < s->count ? &s->pairs[index] : NULL;
}

static json_t *array_of(const double *v, int n)
{
    json_t *a = json_array();
    for (int i = 0; i < n; i++)
        json_array_append_new(a, json_real(v[i]));
    return a;
}

char *store_to_json(const store *s)
{
    json_t *root = json_object();
    json_object_set_new(root, "format", json_string(FORMAT));
    json_object_set_new(root, "version", json_integer(1));
    json_t *arr = json_array();
    for (int i = 0; i < s->count; i++) {
        const station_pair *p = &s->pairs[i];
        json_t *o = json_object();
        json_object_set_new(o, "t_start", json_integer(p->t_start));
        json_object_set_new(o, "t_end", json_integer(p->t_end));
        json_object_set_new(o, "joints", array_of(p->q, p->num_joints));
        json_object_set_new(o, "tracker_position", array_of(p->position, 3));
        json_object_set_new(o, "tracker_orientation", array_of(p->orientation, 4));
        json_object_set_new(o, "joint_samples", json_integer(p->joint_samples));
        json_object_set_new(o, "tracker_samples", json_integer(p->tracker_samples));
        json_object_set_new(o, "tracker_visible", json_integer(p->tracker_visible));
        json_object_set_new(o, "spread_pos", json_real(p->spread_pos));
        json_object_set_new(o, "spread_rot", json_real(p->spread_rot));
        json_object_set_new(o, "error_rms", json_real(p->error_rms));
        if (p->excluded)
            json_object_set_new(o, "excluded", json_true()); /* by command; not solved with */
        json_array_append_new(arr, o);
    }
    json_object_set_new(root, "pairs", arr);
    /* 17 significant digits: doubles survive the round trip exactly. */
    char *text = json_dumps(root, JSON_INDENT(1) | JSON_REAL_PRECISION(17));
    json_decref(root);
    return text;
}

static int get_numbers(json_t *o, const char *key, double *out, int min_n, int max_n, int *n_out)
{
    json_t *a = json_object_get(o, key);
    if (!json_is_array(a))
        return -1;
    int n = (int)json_array_size(a);
    if (n < min_n || n > max_n)
        return -1;
    for (int i = 0; i < n; i++) {
        json_t *v = json_array_get(a, (size_t)i);
        if (!json_is_number(v) || !isfinite(json_number_value(v)))
            return -1;
        out[i] = json_number_value(v);
    }
    if (n_out)
        *n_out = n;
    return 0;
}

static int get_int(json_t *o, const char *key, long long *out)
{
    json_t *v = json_object_get(o, key);
    if (!json_is_integer(v))
        return -1;
    *out = json_integer_value(v);
    return 0;
}

static int get_real(json_t *o, const char *key, double *out)
{
    json_t *v = json_object_get(o, key);
    if (!json_is_number(v) || !isfinite(json_number_value(v)))
        return -1;
    *out = json_number_value(v);
    return 0;
}

int store_from_json(store *s, const char *text, size_t len, const char *name, char *msg,
                    size_t msg_len)
{
    json_error_t je;
    json_t *root = json_loadb(text, len, 0, &je);
    if (root == NULL) {
        snprintf(msg, msg_len, "%s:%d: %s", name, je.line, je.text);
        return -1;
    }
    json_t *fmt = json_object_get(root, "format");
    json_t *arr = json_object_get(root, "pairs");
    if (!json_is_string(fmt) || strcmp(json_string_value(fmt), FORMAT) != 0 ||
        !json_is_array(arr)) {
        snprintf(msg, msg_len,
                 "%s: not an axybd pair file (needs \"format\": \"%s\" and "
                 "\"pairs\": [...])",
                 name, FORMAT);
        json_decref(root);
        return -1;
    }
    int n = (int)json_array_size(arr);
    station_pair *tmp = calloc((size_t)(n > 0 ? n : 1), sizeof *tmp);
    if (tmp == NULL) {
        snprintf(msg, msg_len, "%s: out of memory", name);
        json_decref(root);
        return -1;
    }
    for (int i = 0; i < n; i++) {
        json_t *o = json_array_get(arr, (size_t)i);
        station_pair *p = &tmp[i];
        long long ts = 0, te = 0, js = 0, tsn = 0, tv = 0;
        const char *bad = NULL;
        if (!json_is_object(o))
            bad = "not an object";
        else if (get_int(o, "t_start", &ts) || get_int(o, "t_end", &te))
            bad = "t_start/t_end must be integers";
        else if (get_numbers(o, "joints", p->q, 1, SAMPLE_MAX_JOINTS, &p->num_joints))
            bad = "joints must be 1..16 finite numbers";
        else if (get_numbers(o, "tracker_position", p->position, 3, 3, NULL))
            bad = "tracker_position must be 3 finite numbers";
        else if (get_numbers(o, "tracker_orientation", p->orientation, 4, 4, NULL))
            bad = "tracker_orientation must be 4 finite numbers";
        else if (get_int(o, "joint_samples", &js) || get_int(o, "tracker_samples", &tsn) ||
                 get_int(o, "tracker_visible", &tv))
            bad = "sample counts must be integers";
        else if (get_real(o, "spread_pos", &p->spread_pos) ||
                 get_real(o, "spread_rot", &p->spread_rot) ||
                 get_real(o, "error_rms", &p->error_rms))
            bad = "spread_pos, spread_rot, error_rms must be finite numbers";
        json_t *ex = bad == NULL ? json_object_get(o, "excluded") : NULL;
        if (ex != NULL && !json_is_boolean(ex))
            bad = "excluded must be true or false";
        else if (ex != NULL)
            p->excluded = json_is_true(ex);
        if (bad == NULL) {
            double *q = p->orientation;
            double norm = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
            if (fabs(norm - 1.0) > 1e-9)
                bad = "tracker_orientation is not a unit quaternion";
        }
        if (bad != NULL) {
            snprintf(msg, msg_len, "%s: pair %d: %s", name, i, bad);
            free(tmp);
            json_decref(root);
            return -1;
        }
        p->t_start = ts;
        p->t_end = te;
        p->joint_samples = (int)js;
        p->tracker_samples = (int)tsn;
        p->tracker_visible = (int)tv;
    }
    json_decref(root);
    s->count = 0;
    for (int i = 0; i < n; i++)
        store_add(s, &tmp[i]); /* a smaller max_pairs than at save time keeps the newest */
    free(tmp);
    return 0;
}

char *store_read_file(const char *dir, const char *name, size_t *len, char *msg, size_t msg_len)
{
    char path[4352];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    msg[0] = '\0';
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        if (errno != ENOENT)
            snprintf(msg, msg_len, "%s: %s", path, strerror(errno));
        return NULL;
    }
    struct stat sb;
    if (fstat(fd, &sb) != 0 || sb.st_size > (64 << 20)) {
        snprintf(msg, msg_len, "%s: %s", path, "cannot stat or larger than 64 MiB");
        close(fd);
        return NULL;
    }
    char *buf = malloc((size_t)sb.st_size + 1);
    size_t n = 0;
    while (buf != NULL && n < (size_t)sb.st_size) {
        ssize_t r = read(fd, buf + n, (size_t)sb.st_size - n);
        if (r < 0 && errno == EINTR)
            continue;
        if (r <= 0)
            break;
        n += (size_t)r;
    }
    close(fd);
    if (buf == NULL || n != (size_t)sb.st_size) {
        snprintf(msg, msg_len, "%s: short read", path);
        free(buf);
        return NULL;
    }
    buf[n] = '\0';
    *len = n;
    return buf;
}

static int write_all(int fd, const char *data, size_t len)
{
    while (len > 0) {
        ssize_t w = write(fd, data, len);
        if (w < 0 && errno == EINTR)
            continue;
        if (w <= 0)
            return -1;
        data += w;
        len -= (size_t)w;
    }
    return 0;
}

/* Removes a temporary file on an error path; a failure is added to msg (the caller reports the
 * first error, and a stale temporary is harmless: the next write truncates it). */
static void drop_tmp(const char *tmp, char *msg, size_t msg_len)
{
    if (unlink(tmp) != 0 && errno != ENOENT) {
        size_t n = strlen(msg);
        if (n < msg_len)
            snprintf(msg + n, msg_len - n, " (and %s: unlink: %s)", tmp, strerror(errno));
    }
}

int store_write_file(const char *dir, const char *name, const char *data, size_t len,
                     int keep_backup, char *msg, size_t msg_len)
{
    char path[4352], tmp[4400], bak[4400];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    snprintf(bak, sizeof bak, "%s.bak", path);
    if (mkdir(dir, 0750) != 0 && errno != EEXIST) {
        snprintf(msg, msg_len, "%s: cannot create: %s", dir, strerror(errno));
        return -1;
    }
    int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0640);
    if (fd < 0) {
        snprintf(msg, msg_len, "%s: %s", tmp, strerror(errno));
        return -1;
    }
    if (write_all(fd, data, len) != 0 || fsync(fd) != 0) {
        snprintf(msg, msg_len, "%s: write: %s", tmp, strerror(errno));
        close(fd);
        drop_tmp(tmp, msg, msg_len);
        return -1;
    }
    if (close(fd) != 0) {
        snprintf(msg, msg_len, "%s: close: %s", tmp, strerror(errno));
        drop_tmp(tmp, msg, msg_len);
        return -1;
    }
    if (keep_backup) {
        /* The old generation stays reachable at every instant: hard-link it to .bak (via a
         * temporary name, so .bak itself is replaced atomically) before renaming over it. */
        char baktmp[4410];
        snprintf(baktmp, sizeof baktmp, "%s.tmp", bak);
        if (unlink(baktmp) != 0 && errno != ENOENT) {
            snprintf(msg, msg_len, "%s: unlink: %s", baktmp, strerror(errno));
            drop_tmp(tmp, msg, msg_len);
            return -1;
        }
        if (link(path, baktmp) == 0) {
            if (rename(baktmp, bak) != 0) {
                snprintf(msg, msg_len, "%s: rename: %s", bak, strerror(errno));
                drop_tmp(baktmp, msg, msg_len);
                drop_tmp(tmp, msg, msg_len);
                return -1;
            }
        } else if (errno != ENOENT) {
            snprintf(msg, msg_len, "%s: link: %s", baktmp, strerror(errno));
            drop_tmp(tmp, msg, msg_len);
            return -1;
        }
    }
    if (rename(tmp, path) != 0) {
        snprintf(msg, msg_len, "%s: rename: %s", path, strerror(errno));
        drop_tmp(tmp, msg, msg_len);
        return -1;
    }
    /* The rename itself is durable only once the directory is. */
    int dfd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd < 0 || fsync(dfd) != 0) {
        snprintf(msg, msg_len, "%s: fsync: %s", dir, strerror(errno));
        if (dfd >= 0)
            close(dfd);
        return -1;
    }
    close(dfd);
    return 0;
}

int store_archive(const store *s, char *path, size_t path_len, char *msg, size_t msg_len)
{
    char adir[4352], tmp[4400];
    snprintf(adir, sizeof adir, "%s/archive", s->dir);
    if ((mkdir(s->dir, 0750) != 0 && errno != EEXIST) ||
        (mkdir(adir, 0750) != 0 && errno != EEXIST)) {
        snprintf(msg, msg_len, "%s: cannot create: %s", adir, strerror(errno));
        return -1;
    }
    char *text = store_to_json(s);
    if (text == NULL) {
        snprintf(msg, msg_len, "%s: out of memory", adir);
        return -1;
    }
    snprintf(tmp, sizeof tmp, "%s/.pairs-XXXXXX", adir);
    int fd = mkstemp(tmp);
    if (fd < 0) {
        snprintf(msg, msg_len, "%s: %s", tmp, strerror(errno));
        free(text);
        return -1;
    }
    int ok = fchmod(fd, 0640) == 0 && write_all(fd, text, strlen(text)) == 0 && fsync(fd) == 0;
    int saved = errno;
    free(text);
    close(fd);
    if (!ok) {
        snprintf(msg, msg_len, "%s: write: %s", tmp, strerror(saved));
        unlink(tmp);
        return -1;
    }
    /* link() never replaces an existing name, unlike rename(): an earlier archive of the same
     * second stays, this one gets the next free suffix. */
    char stamp[32];
    time_t now = time(NULL);
    struct tm tm;
    gmtime_r(&now, &tm);
    strftime(stamp, sizeof stamp, "%Y%m%dT%H%M%SZ", &tm);
    int linked = -1;
    for (int n = 0; n < 1000 && linked != 0; n++) {
        if (n == 0)
            snprintf(path, path_len, "%s/pairs-%s.json", adir, stamp);
        else
            snprintf(path, path_len, "%s/pairs-%s-%d.json", adir, stamp, n);
        linked = link(tmp, path);
        if (linked != 0 && errno != EEXIST)
            break;
    }
    saved = errno;
    unlink(tmp);
    if (linked != 0) {
        snprintf(msg, msg_len, "%s: link: %s", path, strerror(saved));
        return -1;
    }
    int dfd = open(adir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd < 0 || fsync(dfd) != 0) {
        snprintf(msg, msg_len, "%s: fsync: %s", adir, strerror(errno));
        if (dfd >= 0)
            close(dfd);
        return -1;
    }
    close(dfd);
    return 0;
}

int store_save(store *s, char *msg, size_t msg_len)
{
    char *text = store_to_json(s);
    if (text == NULL) {
        snprintf(msg, msg_len, "%s/%s: out of memory", s->dir, PAIRS_FILE);
        return -1;
    }
    int rc = store_write_file(s->dir, PAIRS_FILE, text, strlen(text), 1, msg, msg_len);
    free(text);
    return rc;
}

int store_save_restart(store *s, char *msg, size_t msg_len)
{
    char *text = store_to_json(s);
    if (text == NULL) {
        snprintf(msg, msg_len, "%s/%s: out of memory", s->dir, PAIRS_FILE);
        return -1;
    }
    int rc = store_write_file(s->dir, PAIRS_FILE, text, strlen(text), 0, msg, msg_len);
    free(text);
    if (rc != 0)
        return rc;
    /* The .bak of the old history holds pairs that are archived now: a fallback to it (a
     * pairs.json found corrupt at the next start) must not bring them back into the solves. */
    char bak[4400];
    snprintf(bak, sizeof bak, "%s/%s.bak", s->dir, PAIRS_FILE);
    if (unlink(bak) != 0 && errno != ENOENT) {
        snprintf(msg, msg_len, "%s: unlink: %s", bak, strerror(errno));
        return -1;
    }
    int dfd = open(s->dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd < 0 || fsync(dfd) != 0) {
        snprintf(msg, msg_len, "%s: fsync: %s", s->dir, strerror(errno));
        if (dfd >= 0)
            close(dfd);
        return -1;
    }
    close(dfd);
    return 0;
}

/* Never over an earlier .corrupt: RENAME_NOREPLACE (or link + unlink where the file system lacks
 * it); the rename is made durable like a save. */
int store_keep_corrupt(const char *dir, const char *name, char *kept, size_t kept_len, char *msg,
                       size_t msg_len)
{
    char from[4352], to[4400];
    snprintf(from, sizeof from, "%s/%s", dir, name);
    for (int k = 1; k <= 1000; k++) {
        if (k == 1)
            snprintf(to, sizeof to, "%s.corrupt", from);
        else
            snprintf(to, sizeof to, "%s.corrupt.%d", from, k);
        int r = renameat2(AT_FDCWD, from, AT_FDCWD, to, RENAME_NOREPLACE);
        if (r != 0 && (errno == EINVAL || errno == ENOSYS)) {
            r = link(from, to);
            if (r == 0 && unlink(from) != 0) {
                snprintf(msg, msg_len, "%s: unlink after linking it to %s: %s", from, to,
                         strerror(errno));
                return -1;
            }
        }
        if (r == 0) {
            snprintf(kept, kept_len, "%s", strrchr(to, '/') + 1);
            int dfd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
            if (dfd < 0 || fsync(dfd) != 0) {
                snprintf(msg, msg_len, "%s: fsync: %s", dir, strerror(errno));
                if (dfd >= 0)
                    close(dfd);
                return -1;
            }
            close(dfd);
            return 0;
        }
        if (errno != EEXIST) {
            snprintf(msg, msg_len, "%s: cannot keep it aside as %s: %s", from, to, strerror(errno));
            return -1;
        }
    }
    snprintf(msg, msg_len, "%s: cannot keep it aside: %s.corrupt .. .corrupt.1000 all exist", from,
             from);
    return -1;
}

/* 0 loaded; -1 with msg: *why = 0 absent (msg empty), 1 corrupt (read, not valid), 2 cannot be
 * read at all (permissions, I/O: the file may be fine). */
static int load_one(store *s, const char *name, char *msg, size_t msg_len, int *why)
{
    size_t len = 0;
    char *text = store_read_file(s->dir, name, &len, msg, msg_len);
    *why = 0;
    if (text == NULL) {
        *why = msg[0] == '\0' ? 0 : 2;
        return -1;
    }
    char label[4352];
    snprintf(label, sizeof label, "%s/%s", s->dir, name);
    int rc = store_from_json(s, text, len, label, msg, msg_len);
    free(text);
    *why = rc != 0 ? 1 : 0;
    return rc;
}

int store_load(store *s, char *msg, size_t msg_len)
{
    int why;
    msg[0] = '\0';
    s->count = 0;
    if (load_one(s, PAIRS_FILE, msg, msg_len, &why) == 0)
        return 0;
    if (why == 2)
        return -2; /* unreadable is not corrupt: nothing may be moved or overwritten */
    char first[512], kept[64] = "";
    snprintf(first, sizeof first, "%s", msg);
    if (why == 1 && store_keep_corrupt(s->dir, PAIRS_FILE, kept, sizeof kept, msg, msg_len) != 0)
        return -2; /* a corrupt file left in place would become pairs.json.bak at the next save */
    int bwhy;
    char bmsg[512];
    if (load_one(s, PAIRS_FILE ".bak", bmsg, sizeof bmsg, &bwhy) == 0) {
        if (why == 0)
            snprintf(msg, msg_len, "%s missing, loaded %s.bak (%d pairs)", PAIRS_FILE, PAIRS_FILE,
                     s->count);
        else
            snprintf(msg, msg_len, "%s; kept as %s, loaded %s.bak (%d pairs)", first, kept,
                     PAIRS_FILE, s->count);
        return 1;
    }
    s->count = 0;
    if (bwhy == 2) {
        snprintf(msg, msg_len, "%s%s%s", why ? first : "", why ? "; " : "", bmsg);
        return -2;
    }
    if (why == 0 && bwhy == 0)
        return 0; /* a fresh state directory */
    char bkept[64] = "";
    if (bwhy == 1 &&
        store_keep_corrupt(s->dir, PAIRS_FILE ".bak", bkept, sizeof bkept, msg, msg_len) != 0)
        return -2;
    if (why == 0)
        snprintf(msg, msg_len, "%s; kept as %s, starting empty", bmsg, bkept);
    else if (bwhy == 0)
        snprintf(msg, msg_len, "%s; kept as %s, no backup: starting empty", first, kept);
    else
        snprintf(msg, msg_len, "%s; kept as %s; backup also unreadable: %s; kept as %s", first,
                 kept, bmsg, bkept);
    return -1;
}
