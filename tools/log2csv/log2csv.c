/* axyb-log2csv: an axyb-record log (LCM event log) to the two timestamped CSVs of axyb-solve
 * --streams: the tracker's tracker_pose_t messages and the robot's joint_state_t messages, each
 * with its own utime (the host time of the measurement, microseconds), in log order. The log is
 * read with liblcm's event-log reader and decoded with the lcm-gen C types; message MACs are not
 * checked here (axybd checks them live; a log is the operator's own file). */
#include <errno.h>
#include <getopt.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <lcm/eventlog.h>

#include "axyb/version.h"
#include "axyb_joint_state_t.h"
#include "axyb_tracker_pose_t.h"

enum { EXIT_OK = 0, EXIT_FAIL = 1, EXIT_INPUT = 2, EXIT_USAGE = 64 };

static const char help_text[] =
    "Usage: axyb-log2csv [OPTIONS] LOG TRACKER.csv JOINTS.csv\n"
    "Converts an axyb-record log (an LCM event log) into the timestamped CSVs of\n"
    "axyb-solve --streams:\n"
    "  TRACKER.csv  utime,a_tx,a_ty,a_tz,a_qw,a_qx,a_qy,a_qz,visible  (tracker_pose_t)\n"
    "  JOINTS.csv   utime,q1..qN                                       (joint_state_t)\n"
    "utime is each message's own utime (microseconds on the publisher's clock), rows in log\n"
    "order. A sample the tracker did not see is written with visible 0 and an identity pose.\n"
    "\n"
    "Options:\n"
    "  --tracker-channel C  tracker channel (default AXYB_TRACKER)\n"
    "  --joints-channel C   joints channel (default AXYB_JOINTS)\n"
    "  --target ID          only this target_id (required when the log has several)\n"
    "  --robot ID           only this robot_id (required when the log has several)\n"
    "  -h, --help           this text\n"
    "      --version        the version\n"
    "\n"
    "Exit status: 0 written; 2 unreadable or damaged log, undecodable message, several\n"
    "targets or robots without --target/--robot, a changing joint count, or no samples;\n"
    "1 cannot write; 64 usage.\n"
    "Example:\n"
    "  axyb-record --seconds 60 session.lcm\n"
    "  axyb-log2csv session.lcm tracker.csv joints.csv\n"
    "  axyb-solve --model ur5e --streams tracker.csv joints.csv\n";

typedef struct l2c_args {
    const char *log, *tracker_csv, *joints_csv;
    const char *tracker_channel, *joints_channel;
    const char *target, *robot;
} l2c_args;

/* Returns -1 to go on, else the exit status. */
static int l2c_parse_args(int argc, char **argv, l2c_args *a)
{
    static const struct option longopts[] = {{"tracker-channel", required_argument, NULL, 't'},
                                             {"joints-channel", required_argument, NULL, 'j'},
                                             {"target", required_argument, NULL, 'T'},
                                             {"robot", required_argument, NULL, 'R'},
                                             {"help", no_argument, NULL, 'h'},
                                             {"version", no_argument, NULL, 'V'},
                                             {NULL, 0, NULL, 0}};
    memset(a, 0, sizeof *a);
    a->tracker_channel = "AXYB_TRACKER";
    a->joints_channel = "AXYB_JOINTS";
    int c;
    opterr = 0;
    while ((c = getopt_long(argc, argv, ":h", longopts, NULL)) != -1) {
        switch (c) {
        case 't':
            a->tracker_channel = optarg;
            break;
        case 'j':
            a->joints_channel = optarg;
            break;
        case 'T':
            a->target = optarg;
            break;
        case 'R':
            a->robot = optarg;
            break;
        case 'h':
            fputs(help_text, stdout);
            return EXIT_OK;
        case 'V':
            printf("axyb-log2csv " AXYB_VERSION_STRING "\n");
            return EXIT_OK;
        case ':':
            fprintf(stderr, "axyb-log2csv: %s needs an argument (see --help)\n", argv[optind - 1]);
            return EXIT_USAGE;
        default:
            fprintf(stderr, "axyb-log2csv: unknown option '%s' (see --help)\n", argv[optind - 1]);
            return EXIT_USAGE;
        }
    }
    if (argc - optind != 3) {
        fputs("axyb-log2csv: expected LOG TRACKER.csv JOINTS.csv (see --help)\n", stderr);
        return EXIT_USAGE;
    }
    a->log = argv[optind];
    a->tracker_csv = argv[optind + 1];
    a->joints_csv = argv[optind + 2];
    return -1;
}

/* One id per stream: the first seen, unless the user chose one. */
typedef struct l2c_id {
    char first[128];
    int seen, several;
} l2c_id;

static int l2c_id_keep(l2c_id *id, const char *want, const char *have)
{
    if (want != NULL)
        return strcmp(want, have) == 0;
    if (!id->seen) {
        snprintf(id->first, sizeof id->first, "%s", have);
        id->seen = 1;
    } else if (strcmp(id->first, have) != 0) {
        id->several = 1;
    }
    return 1;
}

/* Writes to a temporary file renamed over the target at the end, so a failed conversion
 * leaves no half-written CSV in place. */
typedef struct l2c_out {
    const char *path;
    char tmp[4096];
    FILE *f;
} l2c_out;

static int l2c_open(l2c_out *o, const char *path)
{
    o->path = path;
    if (snprintf(o->tmp, sizeof o->tmp, "%s.tmp", path) >= (int)sizeof o->tmp)
        return -1;
    o->f = fopen(o->tmp, "w");
    return o->f != NULL ? 0 : -1;
}

static int l2c_close(l2c_out *o, int keep)
{
    if (o->f == NULL)
        return 0;
    int bad = ferror(o->f) != 0;
    bad |= fclose(o->f) != 0;
    o->f = NULL;
    if (bad || !keep) {
        remove(o->tmp);
        return bad ? -1 : 0;
    }
    return rename(o->tmp, o->path) == 0 ? 0 : -1;
}

static int l2c_run(const l2c_args *a)
{
    lcm_eventlog_t *log = lcm_eventlog_create(a->log, "r");
    if (log == NULL) {
        fprintf(stderr, "axyb-log2csv: %s: cannot open: %s\n", a->log, strerror(errno));
        return EXIT_INPUT;
    }
    l2c_out ot = {0}, oj = {0};
    if (l2c_open(&ot, a->tracker_csv) != 0 || l2c_open(&oj, a->joints_csv) != 0) {
        fprintf(stderr, "axyb-log2csv: cannot write %s: %s\n",
                ot.f == NULL ? a->tracker_csv : a->joints_csv, strerror(errno));
        l2c_close(&ot, 0);
        l2c_close(&oj, 0);
        lcm_eventlog_destroy(log);
        return EXIT_FAIL;
    }
    fprintf(ot.f,
            "# axyb-log2csv %s, channel %s\nutime,a_tx,a_ty,a_tz,a_qw,a_qx,a_qy,a_qz,visible\n",
            a->log, a->tracker_channel);
    l2c_id tid = {{0}, 0, 0}, rid = {{0}, 0, 0};
    size_t nt = 0, nj = 0;
    int joints = 0;
    int rc = EXIT_OK;
    lcm_eventlog_event_t *ev;
    while (rc == EXIT_OK && (ev = lcm_eventlog_read_next_event(log)) != NULL) {
        if (strcmp(ev->channel, a->tracker_channel) == 0) {
            axyb_tracker_pose_t m;
            if (axyb_tracker_pose_t_decode(ev->data, 0, (int)ev->datalen, &m) < 0) {
                fprintf(stderr,
                        "axyb-log2csv: %s: event %" PRId64 " on %s is not a tracker_pose_t\n",
                        a->log, ev->eventnum, ev->channel);
                rc = EXIT_INPUT;
            } else {
                if (l2c_id_keep(&tid, a->target, m.target_id)) {
                    if (m.visible)
                        fprintf(ot.f, "%" PRId64 ",%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,1\n",
                                m.utime, m.position[0], m.position[1], m.position[2],
                                m.orientation[0], m.orientation[1], m.orientation[2],
                                m.orientation[3]);
                    else
                        fprintf(ot.f, "%" PRId64 ",0,0,0,1,0,0,0,0\n", m.utime);
                    ++nt;
                }
                axyb_tracker_pose_t_decode_cleanup(&m);
            }
        } else if (strcmp(ev->channel, a->joints_channel) == 0) {
            axyb_joint_state_t m;
            if (axyb_joint_state_t_decode(ev->data, 0, (int)ev->datalen, &m) < 0) {
                fprintf(stderr,
                        "axyb-log2csv: %s: event %" PRId64 " on %s is not a joint_state_t\n",
                        a->log, ev->eventnum, ev->channel);
                rc = EXIT_INPUT;
            } else {
                if (l2c_id_keep(&rid, a->robot, m.robot_id)) {
                    if (joints == 0 && m.num_joints >= 1 && m.num_joints <= 16) {
                        joints = m.num_joints;
                        fprintf(oj.f, "# axyb-log2csv %s, channel %s, robot %s\nutime", a->log,
                                a->joints_channel, m.robot_id);
                        for (int j = 1; j <= joints; ++j)
                            fprintf(oj.f, ",q%d", j);
                        fputc('\n', oj.f);
                    }
                    if (m.num_joints != joints) {
                        fprintf(stderr,
                                "axyb-log2csv: %s: event %" PRId64 " on %s has %d joints, the "
                                "first had %d (1..16)\n",
                                a->log, ev->eventnum, ev->channel, m.num_joints, joints);
                        rc = EXIT_INPUT;
                    } else {
                        fprintf(oj.f, "%" PRId64, m.utime);
                        for (int j = 0; j < joints; ++j)
                            fprintf(oj.f, ",%.17g", m.position[j]);
                        fputc('\n', oj.f);
                        ++nj;
                    }
                }
                axyb_joint_state_t_decode_cleanup(&m);
            }
        }
        lcm_eventlog_free_event(ev);
    }
    lcm_eventlog_destroy(log);
    if (rc == EXIT_OK && (tid.several || rid.several)) {
        fprintf(stderr,
                "axyb-log2csv: %s: several %s in the log (the first: %s); choose one with %s\n",
                a->log, tid.several ? "tracker targets" : "robots",
                tid.several ? tid.first : rid.first, tid.several ? "--target" : "--robot");
        rc = EXIT_INPUT;
    }
    if (rc == EXIT_OK && (nt == 0 || nj == 0)) {
        fprintf(stderr, "axyb-log2csv: %s: no %s samples%s\n", a->log,
                nt == 0 ? a->tracker_channel : a->joints_channel,
                (nt == 0 ? a->target : a->robot) != NULL ? " of the chosen id" : "");
        rc = EXIT_INPUT;
    }
    if (l2c_close(&ot, rc == EXIT_OK) != 0 || l2c_close(&oj, rc == EXIT_OK) != 0) {
        fprintf(stderr, "axyb-log2csv: writing the CSVs failed: %s\n", strerror(errno));
        return EXIT_FAIL;
    }
    if (rc == EXIT_OK)
        fprintf(stderr, "axyb-log2csv: %zu tracker samples to %s, %zu joint samples to %s\n", nt,
                a->tracker_csv, nj, a->joints_csv);
    return rc;
}

int main(int argc, char **argv)
{
    l2c_args a;
    int rc = l2c_parse_args(argc, argv, &a);
    if (rc >= 0)
        return rc;
    return l2c_run(&a);
}
