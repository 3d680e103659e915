/* axyb CANopen driver — the SocketCAN path (see canopen_socket.h). */
#include "canopen_socket.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <time.h>
#include <unistd.h>

#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>

static int64_t realtime_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

int canopen_socket_open(const char *ifname, const uint32_t *ids, size_t n_ids, char *err,
                        size_t err_len)
{
    int fd = socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
    if (fd < 0) {
        int e = errno;
        if (e == EAFNOSUPPORT)
            snprintf(err, err_len,
                     "interface %s: this kernel has no SocketCAN (socket(PF_CAN): %s)", ifname,
                     strerror(e));
        else
            snprintf(err, err_len, "interface %s: socket(PF_CAN, SOCK_RAW, CAN_RAW): %s", ifname,
                     strerror(e));
        return -e;
    }
    unsigned idx = if_nametoindex(ifname);
    if (idx == 0) {
        int e = errno == 0 ? ENODEV : errno;
        snprintf(err, err_len, "interface %s: %s", ifname, strerror(e));
        close(fd);
        return -ENODEV;
    }
    /* Exactly the configured ids: the mask covers the EFF and RTR flags, so a 29-bit frame or a
     * remote request with the same low bits does not pass. */
    struct can_filter *flt = calloc(n_ids > 0 ? n_ids : 1, sizeof *flt);
    if (flt == NULL) {
        close(fd);
        snprintf(err, err_len, "interface %s: out of memory", ifname);
        return -ENOMEM;
    }
    for (size_t k = 0; k < n_ids; k++) {
        flt[k].can_id = ids[k] & CAN_SFF_MASK;
        flt[k].can_mask = CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG;
    }
    int rc = setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, flt, (socklen_t)(n_ids * sizeof *flt));
    free(flt);
    if (rc < 0) {
        int e = errno;
        snprintf(err, err_len, "interface %s: setsockopt(CAN_RAW_FILTER): %s", ifname, strerror(e));
        close(fd);
        return -e;
    }
    can_err_mask_t emask = CANOPEN_ERR_MASK;
    if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &emask, sizeof emask) < 0) {
        int e = errno;
        snprintf(err, err_len, "interface %s: setsockopt(CAN_RAW_ERR_FILTER): %s", ifname,
                 strerror(e));
        close(fd);
        return -e;
    }
    int one = 1;
    /* Not fatal: without it, frames are stamped when read, a little later. */
    (void)setsockopt(fd, SOL_SOCKET, SO_TIMESTAMP, &one, sizeof one);
    struct sockaddr_can addr;
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = (int)idx;
    if (bind(fd, (struct sockaddr *)&addr, sizeof addr) < 0) {
        int e = errno;
        snprintf(err, err_len, "interface %s: bind: %s", ifname, strerror(e));
        close(fd);
        return -e;
    }
    return fd;
}

int canopen_socket_adopt(int fd, char *err, size_t err_len)
{
    int type = 0;
    socklen_t tl = sizeof type;
    if (getsockopt(fd, SOL_SOCKET, SO_TYPE, &type, &tl) < 0) {
        snprintf(err, err_len, "fd %d: %s (frames need a datagram socket, not a pipe or file)", fd,
                 strerror(errno));
        return -1;
    }
    if (type != SOCK_DGRAM && type != SOCK_SEQPACKET && type != SOCK_RAW) {
        snprintf(err, err_len,
                 "fd %d: a stream socket loses frame boundaries; use SOCK_DGRAM, "
                 "SOCK_SEQPACKET or a CAN_RAW socket",
                 fd);
        return -1;
    }
    int one = 1;
    (void)setsockopt(fd, SOL_SOCKET, SO_TIMESTAMP, &one, sizeof one);
    return 0;
}

int canopen_socket_recv(int fd, struct can_frame *f, int64_t *utime, char *err, size_t err_len)
{
    struct iovec iov = {.iov_base = f, .iov_len = sizeof *f};
    union {
        char buf[CMSG_SPACE(sizeof(struct timeval))];
        struct cmsghdr align;
    } ctl;
    struct msghdr msg;
    memset(&msg, 0, sizeof msg);
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = ctl.buf;
    msg.msg_controllen = sizeof ctl.buf;
    ssize_t n = recvmsg(fd, &msg, MSG_DONTWAIT | MSG_TRUNC);
    if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)
            return CANOPEN_RECV_NONE;
        snprintf(err, err_len, "fd %d: recvmsg: %s", fd, strerror(errno));
        return CANOPEN_RECV_FAILED;
    }
    if (n == 0) {
        /* A zero-length datagram is possible on SOCK_DGRAM but never a CAN frame; on
         * SOCK_SEQPACKET and after shutdown it is the end. Both end the input here. */
        snprintf(err, err_len, "fd %d: end of input (peer closed)", fd);
        return CANOPEN_RECV_EOF;
    }
    if ((size_t)n < sizeof *f) {
        snprintf(err, err_len, "fd %d: datagram of %zd bytes, a can_frame has %zu", fd, n,
                 sizeof *f);
        return CANOPEN_RECV_SHORT;
    }
    if ((size_t)n > sizeof *f || (msg.msg_flags & MSG_TRUNC)) {
        snprintf(err, err_len, "fd %d: datagram of %zd bytes, a can_frame has %zu (CAN FD?)", fd, n,
                 sizeof *f);
        return CANOPEN_RECV_LONG;
    }
    *utime = -1;
    for (struct cmsghdr *c = CMSG_FIRSTHDR(&msg); c != NULL; c = CMSG_NXTHDR(&msg, c)) {
        if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMP &&
            c->cmsg_len >= CMSG_LEN(sizeof(struct timeval))) {
            struct timeval tv;
            memcpy(&tv, CMSG_DATA(c), sizeof tv);
            *utime = (int64_t)tv.tv_sec * 1000000 + tv.tv_usec;
        }
    }
    if (*utime < 0)
        *utime = realtime_us();
    return CANOPEN_RECV_FRAME;
}

int canopen_socket_send(int fd, const struct can_frame *f)
{
    ssize_t n = send(fd, f, sizeof *f, MSG_DONTWAIT | MSG_NOSIGNAL);
    if (n < 0)
        return -errno;
    if ((size_t)n != sizeof *f)
        return -EIO;
    return 0;
}
