#include "syshelp.h"

#include <errno.h>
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

#include "axyb_calibration_t.h"
#include "axyb_daemon_status_t.h"
#include "test_lcm_url.h"
#include "test_spawn.h"

extern char **environ;

void sys_url(int port, char *out, size_t len)
{
    test_lcm_url(port, out, len);
}

void sys_tmpdir(const char *name, char *out, size_t len)
{
    char base[512];
    snprintf(base, sizeof base, "%s/tests/system/run", AXYB_BINARY_DIR);
    mkdir(base, 0755);
    snprintf(out, len, "%s/%s-XXXXXX", base, name);
    if (!mkdtemp(out)) {
        perror("mkdtemp");
        abort();
    }
}

void sys_write_config(const char *path, const char *url, const char *state_dir, const char *extra)
{
    FILE *f = fopen(path, "w");
    if (!f) {
        perror(path);
        abort();
    }
    fprintf(f,
            "# written by a system test\n"
            "[lcm]\nurl = %s\n\n"
            "[tracker]\nsource = lcm\nchannel = AXYB_TRACKER\n\n"
            "[joints]\nsource = lcm\nchannel = AXYB_JOINTS\n\n"
            "[robot]\nmodel = puma560\n\n"
            "[state]\ndirectory = %s\n\n%s",
            url, state_dir, extra ? extra : "");
    fclose(f);
}

pid_t sys_spawn(char *const argv[], const char *log_path, char *const env[])
{
    int log = open(log_path, O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    int null = open("/dev/null", O_RDONLY | O_CLOEXEC);
    if (log < 0 || null < 0) {
        fprintf(stderr, "spawn %s: %s: %s\n", argv[0], log < 0 ? log_path : "/dev/null",
                strerror(errno));
        if (log >= 0)
            close(log);
        if (null >= 0)
            close(null);
        return -1;
    }
    /* The child's environment: ours, minus what would redirect it, plus env. */
    size_t n = 0, extra = 0;
    while (environ[n])
        n++;
    while (env && env[extra])
        extra++;
    char **e = calloc(n + extra + 1, sizeof *e);
    size_t k = 0;
    for (size_t i = 0; i < n; i++)
        if (strncmp(environ[i], "STATE_DIRECTORY=", 16) != 0 &&
            strncmp(environ[i], "NOTIFY_SOCKET=", 14) != 0)
            e[k++] = environ[i];
    for (size_t i = 0; i < extra; i++)
        e[k++] = env[i];
    e[k] = NULL;
    /* Dies with the test (test_spawn.h), stdout and stderr appended to the log. */
    pid_t pid = test_spawn(argv[0], argv, e, null, log, log);
    int err = errno;
    close(log);
    close(null);
    free(e);
    if (pid < 0) {
        fprintf(stderr, "spawn %s: %s\n", argv[0], strerror(err));
        return -1;
    }
    return pid;
}

static double mono(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static int decode_status(int st)
{
    if (WIFEXITED(st))
        return WEXITSTATUS(st);
    if (WIFSIGNALED(st))
        return 128 + WTERMSIG(st);
    return -1;
}

int sys_wait(pid_t pid, double timeout_s)
{
    double end = mono() + timeout_s;
    for (;;) {
        int st;
        pid_t r = waitpid(pid, &st, WNOHANG);
        if (r == pid)
            return decode_status(st);
        if (r < 0)
            return -1;
        if (mono() > end)
            return -2;
        usleep(10000);
    }
}

int sys_stop(pid_t pid, double timeout_s)
{
    if (pid <= 0)
        return -1;
    kill(pid, SIGTERM);
    int rc = sys_wait(pid, timeout_s);
    if (rc == -2) {
        kill(pid, SIGKILL);
        sys_wait(pid, 5);
        return -1;
    }
    return rc;
}

int sys_stop_listening(lcm_t *lcm, pid_t pid, double timeout_s)
{
    if (pid <= 0)
        return -1;
    kill(pid, SIGTERM);
    for (double t = 0; t < timeout_s; t += 0.05) {
        lcm_handle_timeout(lcm, 50);
        int rc = sys_wait(pid, 0);
        if (rc != -2)
            return rc;
    }
    sys_stop(pid, 1.0); /* then SIGKILL */
    return -1;          /* not stopped in time */
}

void sys_dump(const char *log_path)
{
    FILE *f = fopen(log_path, "r");
    if (!f)
        return;
    fseek(f, 0, SEEK_END);
    long size = ftell(f);
    fseek(f, size > 6000 ? size - 6000 : 0, SEEK_SET);
    printf("---- %s (tail)\n", log_path);
    char buf[1024];
    size_t got;
    while ((got = fread(buf, 1, sizeof buf, f)) > 0)
        fwrite(buf, 1, got, stdout);
    printf("----\n");
    fclose(f);
}

static void pose_to_transform(const axyb_pose_t *p, axyb_transform *out)
{
    axyb_quat q = {p->orientation[0], p->orientation[1], p->orientation[2], p->orientation[3]};
    axyb_error err;
    if (axyb_transform_from_quat(&q, p->position, 1e-6, out, &err) != AXYB_OK)
        memset(out, 0, sizeof *out); /* not a rotation: fails every comparison */
}

static void on_calibration(const lcm_recv_buf_t *rb, const char *ch, const axyb_calibration_t *m,
                           void *user)
{
    (void)rb;
    (void)ch;
    sys_calibration *c = &((sys_listener *)user)->cal;
    c->received++;
    c->status = m->status;
    c->num_pairs = m->num_pairs;
    snprintf(c->method, sizeof c->method, "%s", m->method);
    pose_to_transform(&m->tool_in_flange, &c->tool);
    pose_to_transform(&m->base_in_world, &c->base);
    c->rms_position = m->rms_position;
    c->rms_rotation = m->rms_rotation;
    c->num_residuals = m->num_residuals;
    snprintf(c->diagnostics, sizeof c->diagnostics, "%s", m->diagnostics);
}

static void on_status(const lcm_recv_buf_t *rb, const char *ch, const axyb_daemon_status_t *m,
                      void *user)
{
    (void)rb;
    (void)ch;
    sys_status *s = &((sys_listener *)user)->status;
    s->received++;
    snprintf(s->state, sizeof s->state, "%s", m->state);
    s->pairs = m->pairs;
    s->stations_rejected = m->stations_rejected;
    snprintf(s->last_rejection, sizeof s->last_rejection, "%s", m->last_rejection);
    s->invalid = m->invalid_messages;
    s->undecodable = m->undecodable_messages;
    s->dropped = m->dropped_samples;
    s->interleaved = m->interleaved_samples;
    s->unauthenticated = m->unauthenticated_messages;
    s->refused_commands = m->refused_commands;
    snprintf(s->last_error, sizeof s->last_error, "%s", m->last_error);
}

int sys_listen(sys_listener *l, const char *url)
{
    memset(l, 0, sizeof *l);
    l->lcm = lcm_create(url);
    if (!l->lcm)
        return -1;
    l->sub_cal = axyb_calibration_t_subscribe(l->lcm, "AXYB_CALIBRATION", on_calibration, l);
    l->sub_status = axyb_daemon_status_t_subscribe(l->lcm, "AXYB_STATUS", on_status, l);
    return 0;
}

void sys_pump(sys_listener *l, double timeout_s, int min_pairs)
{
    double end = mono() + timeout_s;
    for (;;) {
        if (min_pairs > 0 && l->cal.received && l->cal.num_pairs >= min_pairs)
            return;
        double left = end - mono();
        if (left <= 0)
            return;
        lcm_handle_timeout(l->lcm, left > 0.1 ? 100 : (int)(left * 1000) + 1);
    }
}

void sys_unlisten(sys_listener *l)
{
    if (!l->lcm)
        return;
    axyb_calibration_t_unsubscribe(l->lcm, l->sub_cal);
    axyb_daemon_status_t_unsubscribe(l->lcm, l->sub_status);
    lcm_destroy(l->lcm);
    l->lcm = NULL;
}

void sys_errors(const axyb_transform *est, const axyb_transform *truth, double *pos,
                double *rot_deg)
{
    double d2 = 0;
    for (int i = 0; i < 3; i++)
        d2 += (est->t[i] - truth->t[i]) * (est->t[i] - truth->t[i]);
    *pos = sqrt(d2);
    *rot_deg = axyb_rotation_angle_between(est->R, truth->R) * 180.0 / M_PI;
}
