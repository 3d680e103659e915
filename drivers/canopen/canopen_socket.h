/* axyb CANopen driver — the SocketCAN path: a CAN_RAW socket bound to one interface, receive
 * filters for the configured COB-IDs, error frames, reception timestamps.
 *
 * The same receive/send helpers serve a descriptor handed over by a caller (`fd = N`), which must
 * keep datagram boundaries (a SocketCAN socket, or an AF_UNIX SOCK_DGRAM/SOCK_SEQPACKET socket in
 * tests: this machine's kernel has no AF_CAN). One datagram = one 16-byte `struct can_frame`. */
#ifndef AXYB_CANOPEN_SOCKET_H
#define AXYB_CANOPEN_SOCKET_H

#include <stddef.h>
#include <stdint.h>

#include <linux/can.h>

/* Error classes the driver asks the kernel for (CAN_RAW_ERR_FILTER). */
#define CANOPEN_ERR_MASK                                                                           \
    (CAN_ERR_TX_TIMEOUT | CAN_ERR_CRTL | CAN_ERR_ACK | CAN_ERR_BUSOFF | CAN_ERR_RESTARTED)

/* Opens a CAN_RAW socket on `ifname`, installs filters passing exactly the given 11-bit data
 * frame ids (standard, non-RTR), enables the error frames of CANOPEN_ERR_MASK and SO_TIMESTAMP.
 * Returns the fd, or -errno with err naming the step: -EAFNOSUPPORT when the kernel has no
 * SocketCAN at all, -ENODEV when the interface does not exist (yet). */
int canopen_socket_open(const char *ifname, const uint32_t *ids, size_t n_ids, char *err,
                        size_t err_len);

/* Checks that fd is a datagram-preserving socket and asks for SO_TIMESTAMP on it. Returns 0, or
 * -1 with err saying why the descriptor cannot carry CAN frames. */
int canopen_socket_adopt(int fd, char *err, size_t err_len);

enum {
    CANOPEN_RECV_FRAME = 1,   /* *f and *utime filled */
    CANOPEN_RECV_NONE = 0,    /* nothing to read now (EAGAIN) */
    CANOPEN_RECV_EOF = -1,    /* peer closed (fd path) */
    CANOPEN_RECV_FAILED = -2, /* read error: errno kept, err filled */
    CANOPEN_RECV_SHORT = -3,  /* a datagram shorter than a can_frame */
    CANOPEN_RECV_LONG = -4    /* a datagram longer than a can_frame (CAN FD?) */
};

/* Receives one frame without blocking. *utime: the kernel's SO_TIMESTAMP (CLOCK_REALTIME us)
 * when present, else the realtime clock now. */
int canopen_socket_recv(int fd, struct can_frame *f, int64_t *utime, char *err, size_t err_len);

/* Sends one frame without blocking. Returns 0, or -errno. */
int canopen_socket_send(int fd, const struct can_frame *f);

#endif
