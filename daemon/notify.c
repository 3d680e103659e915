/* axybd — systemd notify protocol (see notify.h). */
#include "notify.h"

#include <errno.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

struct notify {
    int fd;
    struct sockaddr_un addr;
    socklen_t addr_len;
    uint64_t watchdog_usec;
};

notify *notify_open(char *err, size_t err_len)
{
    notify *n = calloc(1, sizeof *n);
    if (n == NULL)
        return NULL;
    n->fd = -1;
    err[0] = '\0';
    const char *wd = getenv("WATCHDOG_USEC");
    const char *wpid = getenv("WATCHDOG_PID");
    if (wd != NULL) {
        char *end;
        unsigned long long v = strtoull(wd, &end, 10);
        int ours = wpid == NULL || strtol(wpid, NULL, 10) == (long)getpid();
        if (*end == '\0' && v > 0 && ours)
            n->watchdog_usec = v;
    }
    const char *path = getenv("NOTIFY_SOCKET");
    if (path == NULL || path[0] == '\0')
        return n;
    size_t len = strlen(path);
    if ((path[0] != '/' && path[0] != '@') || len >= sizeof n->addr.sun_path) {
        snprintf(err, err_len, "NOTIFY_SOCKET '%s' is not an absolute or abstract socket path",
                 path);
        n->watchdog_usec = 0;
        return n;
    }
    n->addr.sun_family = AF_UNIX;
    memcpy(n->addr.sun_path, path, len);
    if (path[0] == '@')
        n->addr.sun_path[0] = '\0'; /* abstract namespace: the name is not NUL-terminated */
    n->addr_len = (socklen_t)(offsetof(struct sockaddr_un, sun_path) + len + (path[0] == '/'));
    n->fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    if (n->fd < 0) {
        snprintf(err, err_len, "notify socket: %s", strerror(errno));
        n->watchdog_usec = 0;
    }
    return n;
}

void notify_close(notify *n)
{
    if (n == NULL)
        return;
    if (n->fd >= 0)
        close(n->fd);
    free(n);
}

int notify_enabled(const notify *n)
{
    return n->fd >= 0;
}

int notify_send(notify *n, const char *msg)
{
    if (n->fd < 0)
        return 0;
    ssize_t r = sendto(n->fd, msg, strlen(msg), MSG_NOSIGNAL, (const struct sockaddr *)&n->addr,
                       n->addr_len);
    return r < 0 ? -1 : 0;
}

uint64_t notify_watchdog_usec(const notify *n)
{
    return n->fd >= 0 ? n->watchdog_usec : 0;
}
