/* axybd — the daemon: wires config, inputs, station detector, pair store, solve policy, LCM
 * publishing and systemd notification into one single-threaded event loop. */
#ifndef AXYBD_DAEMON_H
#define AXYBD_DAEMON_H

/* Runs until SIGTERM/SIGINT. Returns the process exit status (0 clean, 1 runtime failure,
 * 2 bad configuration). */
int daemon_run(const char *config_path);

#endif
