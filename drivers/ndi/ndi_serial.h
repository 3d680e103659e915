/* The serial side of the NDI driver: termios raw 8N1, rates, break. Non-blocking descriptors. */
#ifndef AXYB_NDI_SERIAL_H
#define AXYB_NDI_SERIAL_H

#include <stddef.h>

/* Opens path read/write, non-blocking, no controlling tty, raw 8N1 at 9600 without handshake.
 * Returns the fd or -1 with err naming the call, the path and errno. */
int ndi_serial_open(const char *path, char *err, size_t err_len);
/* Sets input and output rate (the host retune after COMM). 0 or -1 with err. */
int ndi_serial_set_baud(int fd, int baud, char *err, size_t err_len);
/* 1 when termios has a rate constant for baud (14400 and 1228739 have none on Linux). */
int ndi_serial_baud_supported(int baud);
/* The rate the termios of fd reports (cfgetospeed), in baud; -1 when unknown. */
int ndi_serial_get_baud(int fd);
/* 1 when fd is a Unix98 pseudo-terminal slave (character major 136..143). */
int ndi_serial_is_pty(int fd);
/* Discards unread input and unsent output, then sends a break (tcsendbreak); on a pty, where
 * a break is not observable, it writes one NUL byte instead (axyb-sim-ndi's break stand-in). */
int ndi_serial_break(int fd, char *err, size_t err_len);

#endif
