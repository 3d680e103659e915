/* axyb CANopen driver — options (documented in canopen.h) parsed into one struct. */
#ifndef AXYB_CANOPEN_CONFIG_H
#define AXYB_CANOPEN_CONFIG_H

#include <stddef.h>
#include <stdint.h>

#include <net/if.h>

#include "canopen_decode.h"
#include "driver.h"

#define CANOPEN_DEFAULT_COUNTS_PER_REV 1048576.0 /* 2^20: a 20-bit single-turn encoder */

typedef enum canopen_input {
    CANOPEN_INPUT_NONE = 0,
    CANOPEN_INPUT_INTERFACE,
    CANOPEN_INPUT_CANDUMP,
    CANOPEN_INPUT_FD
} canopen_input;

typedef struct canopen_config {
    canopen_input input;
    char interface[IF_NAMESIZE];
    char candump[1024];
    int fd;
    int pace_fast;
    canopen_map map;
    int sync;
    double sync_hz;
    int64_t window_us;
    int timeout_ms;
    char robot_id[SAMPLE_ID_LEN];
} canopen_config;

/* Defaults, then the options; errors name the line and key. Returns 0 or -1. */
int canopen_config_parse(const driver_option *opts, size_t n_opts, canopen_config *cfg, char *err,
                         size_t err_len);

/* The default mapping of joint j (0-based): node j+1, TPDO1, byte 0, scale, sign +1. */
void canopen_joint_default(canopen_joint_map *jm, int j, double scale);

#endif
