/* termios for the NDI driver. */
#include "ndi_serial.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <termios.h>
#include <unistd.h>

static const struct {
    int baud;
    speed_t speed;
} rates[] = {
    {9600, B9600},   {19200, B19200},   {38400, B38400},
    {57600, B57600}, {115200, B115200}, {921600, B921600},
    /* 14400 and 1228739 have no termios constant; such rates need a custom divisor (not done). */
};

static speed_t to_speed(int baud)
{
    for (size_t i = 0; i < sizeof rates / sizeof rates[0]; i++)
        if (rates[i].baud == baud)
            return rates[i].speed;
    return (speed_t)-1;
}

int ndi_serial_baud_supported(int baud)
{
    return to_speed(baud) != (speed_t)-1;
}

int ndi_serial_get_baud(int fd)
{
    struct termios t;
    if (tcgetattr(fd, &t) != 0)
        return -1;
    speed_t s = cfgetospeed(&t);
    for (size_t i = 0; i < sizeof rates / sizeof rates[0]; i++)
        if (rates[i].speed == s)
            return rates[i].baud;
    return -1;
}

int ndi_serial_set_baud(int fd, int baud, char *err, size_t err_len)
{
    speed_t s = to_speed(baud);
    struct termios t;
    if (s == (speed_t)-1) {
        snprintf(err, err_len, "baud %d: no termios rate for it on this host", baud);
        return -1;
    }
    /* Wait until the OKAY of COMM (sent at the old rate) is out before retuning. */
    if (tcgetattr(fd, &t) != 0 || cfsetispeed(&t, s) != 0 || cfsetospeed(&t, s) != 0 ||
        tcsetattr(fd, TCSANOW, &t) != 0) {
        snprintf(err, err_len, "termios rate %d: %s", baud, strerror(errno));
        return -1;
    }
    return 0;
}

int ndi_serial_open(const char *path, char *err, size_t err_len)
{
    int fd = open(path, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
        snprintf(err, err_len, "open %s: %s", path, strerror(errno));
        return -1;
    }
    struct termios t;
    if (tcgetattr(fd, &t) != 0) {
        snprintf(err, err_len, "%s is not a serial device (tcgetattr: %s)", path, strerror(errno));
        close(fd);
        return -1;
    }
    /* Raw 8N1, no handshake, no echo or CR/LF translation: the replies are binary-safe. */
    cfmakeraw(&t);
    t.c_cflag &= ~(tcflag_t)(CSTOPB | PARENB | CRTSCTS | CSIZE);
    t.c_cflag |= CS8 | CLOCAL | CREAD;
    t.c_iflag &= ~(tcflag_t)(IXON | IXOFF | IXANY);
    /* VMIN 1: with O_NONBLOCK an empty line reads EAGAIN, so a read of 0 means hang-up (with
     * VMIN 0 a tty reads 0 whenever nothing is waiting, indistinguishable from EOF). */
    t.c_cc[VMIN] = 1;
    t.c_cc[VTIME] = 0;
    cfsetispeed(&t, B9600);
    cfsetospeed(&t, B9600);
    if (tcsetattr(fd, TCSANOW, &t) != 0) {
        snprintf(err, err_len, "%s: tcsetattr: %s", path, strerror(errno));
        close(fd);
        return -1;
    }
    return fd;
}

int ndi_serial_is_pty(int fd)
{
    struct stat st;
    if (fstat(fd, &st) != 0 || !S_ISCHR(st.st_mode))
        return 0;
    unsigned maj = major(st.st_rdev);
    return maj >= 136 && maj <= 143;
}

int ndi_serial_break(int fd, char *err, size_t err_len)
{
    tcflush(fd, TCIOFLUSH);
    /* Duration 0: 0.25..0.5 s on Linux, what the device needs (about 300 ms). It blocks that
     * long: the one bounded wait of the handshake (driver.h allows it at connect time). */
    if (tcsendbreak(fd, 0) != 0) {
        snprintf(err, err_len, "tcsendbreak: %s", strerror(errno));
        return -1;
    }
    if (ndi_serial_is_pty(fd)) {
        static const char nul = 0;
        if (write(fd, &nul, 1) != 1) {
            snprintf(err, err_len, "break stand-in (NUL) write: %s", strerror(errno));
            return -1;
        }
    }
    return 0;
}
