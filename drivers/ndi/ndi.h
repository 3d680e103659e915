/* axyb drivers — NDI Combined API tracker (Polaris, Aurora, Vega) over a serial line.
 *
 * Options (the `[tracker]` section of axybd's config, or `axyb-bridge ndi --opt key=value`):
 *   device      serial device path, e.g. /dev/ttyUSB0, a pty or a symlink to one (required)
 *   baud        rate after COMM: 9600 19200 38400 57600 115200 921600 (115200); the NDI rates
 *               14400 and 1228739 have no termios constant and are refused
 *   mode        tx | bx: text or binary tracking replies (bx)
 *   rate_hz     polling rate, 1..1000 (60)
 *   handle      port handle to report, hex (e.g. 0A); empty = every enabled handle
 *   target_id   target id put in the samples (default: the handle as two hex digits)
 *   tracker_id  tracker id put in the samples (ndi0)
 *   frame_hz    the tracker's frame rate for timestamp smoothing; 0 = estimate it (0)
 *   timeout_ms  reply timeout for ordinary commands (1000); the reset allows 5000
 *
 * The driver never blocks: every reply wait is a deadline handled in on_timer. The start-up
 * sequence is break (reply RESETBE6F) -> INIT -> COMM (host retuned after OKAY and a 100 ms
 * settle) -> PHSR 02 / PINIT each -> PHSR 03 / PENA each -> TSTART -> TX or BX polls; TSTOP on
 * close. EOF, EIO or hang-up takes the link down; reconnects back off 250 ms .. 8 s.
 *
 * Pseudo-terminal stand-ins (a pty has neither a break nor a line rate): tcsendbreak() is always
 * called, and when the device is a Unix98 pty slave (character major 136..143) the driver also
 * writes one NUL byte, which axyb-sim-ndi treats as the break. Baud changes are real termios
 * calls on the pty; Linux keeps the rate in the pty's termios and reports it on the master too,
 * so the simulator checks that the host retuned. */
#ifndef AXYB_DRIVERS_NDI_H
#define AXYB_DRIVERS_NDI_H

#include "driver.h"

extern const driver_type ndi_driver_type;

#endif
