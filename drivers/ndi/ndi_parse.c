/* NDI TX / BX / PHSR / ERROR reply parsing. */
#include "ndi_parse.h"

#include "ndi_crc.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static int hexval(uint8_t c)
{
    if (c >= '0' && c <= '9')
        return c - '0';
    if (c >= 'A' && c <= 'F')
        return c - 'A' + 10;
    if (c >= 'a' && c <= 'f')
        return c - 'a' + 10;
    return -1;
}

/* k hex digits at s[*i]; advances *i. */
static int hex_field(const uint8_t *s, size_t n, size_t *i, int k, uint32_t *v)
{
    if (*i + (size_t)k > n)
        return -1;
    uint32_t r = 0;
    for (int j = 0; j < k; j++) {
        int h = hexval(s[*i + (size_t)j]);
        if (h < 0)
            return -1;
        r = (r << 4) | (uint32_t)h;
    }
    *v = r;
    *i += (size_t)k;
    return 0;
}

/* sign + k decimal digits, scaled. */
static int dec_field(const uint8_t *s, size_t n, size_t *i, int k, double scale, double *v)
{
    if (*i + 1 + (size_t)k > n)
        return -1;
    uint8_t sign = s[*i];
    if (sign != '+' && sign != '-')
        return -1;
    long r = 0;
    for (int j = 1; j <= k; j++) {
        uint8_t c = s[*i + (size_t)j];
        if (c < '0' || c > '9')
            return -1;
        r = r * 10 + (c - '0');
    }
    *v = (sign == '-' ? -(double)r : (double)r) * scale;
    *i += 1 + (size_t)k;
    return 0;
}

static int starts(const uint8_t *s, size_t n, size_t i, const char *w)
{
    size_t k = strlen(w);
    return i + k <= n && memcmp(s + i, w, k) == 0;
}

#define FAIL(...)                                                                                  \
    do {                                                                                           \
        snprintf(err, err_len, __VA_ARGS__);                                                       \
        return -1;                                                                                 \
    } while (0)

int ndi_parse_tx(const uint8_t *s, size_t n, ndi_tracking *out, char *err, size_t err_len)
{
    size_t i = 0;
    uint32_t count;
    memset(out, 0, sizeof *out);
    if (hex_field(s, n, &i, 2, &count) != 0)
        FAIL("TX reply: no handle count at byte 0");
    if (count > NDI_MAX_HANDLES)
        FAIL("TX reply: %u handles, more than %d", (unsigned)count, NDI_MAX_HANDLES);
    for (uint32_t k = 0; k < count; k++) {
        ndi_handle_data h = {0};
        uint32_t v;
        size_t at = i;
        if (hex_field(s, n, &i, 2, &v) != 0)
            FAIL("TX reply: bad handle number at byte %zu", at);
        h.handle = (int)v;
        if (starts(s, n, i, "UNOCCUPIED")) {
            i += 10;
            if (i >= n || s[i] != '\n')
                FAIL("TX reply: handle %02X: no line feed at byte %zu", h.handle, i);
            i++;
            continue; /* a port without a tool carries no data */
        }
        int need_status = 1;
        if (starts(s, n, i, "MISSING")) {
            h.status = NDI_HANDLE_MISSING;
            i += 7;
        } else if (starts(s, n, i, "DISABLED")) {
            h.status = NDI_HANDLE_DISABLED;
            i += 8;
            need_status = i < n && s[i] != '\n'; /* optional for a disabled handle */
        } else {
            h.status = NDI_HANDLE_VALID;
            for (int j = 0; j < 4; j++) {
                at = i;
                if (dec_field(s, n, &i, 5, 1e-4, &h.q[j]) != 0)
                    FAIL("TX reply: handle %02X: bad quaternion field %d at byte %zu", h.handle, j,
                         at);
            }
            for (int j = 0; j < 3; j++) {
                at = i;
                if (dec_field(s, n, &i, 6, 1e-2, &h.t[j]) != 0)
                    FAIL("TX reply: handle %02X: bad translation field %d at byte %zu", h.handle, j,
                         at);
            }
            at = i;
            if (dec_field(s, n, &i, 5, 1e-4, &h.error) != 0)
                FAIL("TX reply: handle %02X: bad error field at byte %zu", h.handle, at);
        }
        if (need_status) {
            at = i;
            if (hex_field(s, n, &i, 8, &h.port_status) != 0)
                FAIL("TX reply: handle %02X: bad port status at byte %zu", h.handle, at);
            at = i;
            if (hex_field(s, n, &i, 8, &h.frame) != 0)
                FAIL("TX reply: handle %02X: bad frame number at byte %zu", h.handle, at);
            h.has_frame = 1;
        }
        if (i >= n || s[i] != '\n')
            FAIL("TX reply: handle %02X: no line feed at byte %zu", h.handle, i);
        i++;
        out->h[out->n++] = h;
    }
    uint32_t sys;
    size_t at = i;
    if (hex_field(s, n, &i, 4, &sys) != 0)
        FAIL("TX reply: bad system status at byte %zu", at);
    if (i != n)
        FAIL("TX reply: %zu unexpected bytes after the system status at byte %zu", n - i, i);
    out->system_status = (uint16_t)sys;
    return 0;
}

static uint32_t le32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static double lef32(const uint8_t *p)
{
    uint32_t u = le32(p);
    float f;
    memcpy(&f, &u, sizeof f);
    return (double)f;
}

int ndi_parse_bx(const uint8_t *b, size_t n, ndi_tracking *out, char *err, size_t err_len)
{
    memset(out, 0, sizeof *out);
    if (n < 1)
        FAIL("BX reply: empty body");
    size_t i = 1;
    unsigned count = b[0];
    if (count > NDI_MAX_HANDLES)
        FAIL("BX reply: %u handles, more than %d", count, NDI_MAX_HANDLES);
    for (unsigned k = 0; k < count; k++) {
        ndi_handle_data h = {0};
        if (i + 2 > n)
            FAIL("BX reply: handle %u: body ends at byte %zu", k, n);
        h.handle = b[i];
        unsigned st = b[i + 1];
        i += 2;
        if (st == NDI_HANDLE_DISABLED) {
            h.status = NDI_HANDLE_DISABLED;
            out->h[out->n++] = h;
            continue;
        }
        if (st == NDI_HANDLE_VALID) {
            if (i + 32 > n)
                FAIL("BX reply: handle %02X: transform cut at byte %zu", h.handle, n);
            for (int j = 0; j < 4; j++)
                h.q[j] = lef32(b + i + 4 * (size_t)j);
            for (int j = 0; j < 3; j++)
                h.t[j] = lef32(b + i + 16 + 4 * (size_t)j);
            h.error = lef32(b + i + 28);
            i += 32;
        } else if (st != NDI_HANDLE_MISSING) {
            FAIL("BX reply: handle %02X: unknown handle status 0x%02X at byte %zu", h.handle, st,
                 i - 1);
        }
        h.status = (ndi_handle_status)st;
        if (i + 8 > n)
            FAIL("BX reply: handle %02X: port status/frame cut at byte %zu", h.handle, n);
        h.port_status = le32(b + i);
        h.frame = le32(b + i + 4);
        h.has_frame = 1;
        i += 8;
        out->h[out->n++] = h;
    }
    if (i + 2 != n)
        FAIL("BX reply: system status expected at byte %zu, body has %zu bytes", i, n);
    out->system_status = (uint16_t)(b[i] | (b[i + 1] << 8));
    return 0;
}

int ndi_parse_error(const uint8_t *s, size_t n, int *code)
{
    if (n != 7 || memcmp(s, "ERROR", 5) != 0)
        return 0;
    int a = hexval(s[5]), b = hexval(s[6]);
    if (a < 0 || b < 0)
        return 0;
    *code = a * 16 + b;
    return 1;
}

int ndi_parse_phsr(const uint8_t *s, size_t n, int *handles, int max, char *err, size_t err_len)
{
    size_t i = 0;
    uint32_t count;
    if (hex_field(s, n, &i, 2, &count) != 0)
        FAIL("PHSR reply: no handle count at byte 0");
    int stored = 0;
    for (uint32_t k = 0; k < count; k++) {
        uint32_t h, st;
        size_t at = i;
        if (hex_field(s, n, &i, 2, &h) != 0 || hex_field(s, n, &i, 3, &st) != 0)
            FAIL("PHSR reply: bad handle entry %u at byte %zu", (unsigned)k, at);
        if (stored < max)
            handles[stored++] = (int)h;
    }
    if (i != n)
        FAIL("PHSR reply: %zu unexpected bytes at byte %zu", n - i, i);
    return stored;
}

/* ---- formatting ---- */

size_t ndi_format_text(const char *body, uint8_t *out, size_t cap)
{
    size_t n = strlen(body);
    if (n + 6 > cap)
        return 0;
    memcpy(out, body, n);
    uint16_t crc = ndi_crc16(body, n);
    snprintf((char *)out + n, 6, "%04X", crc);
    out[n + 4] = '\r';
    return n + 5;
}

/* sign + k digits of round(v / scale), clamped to the field. */
static void put_dec(char **p, double v, double scale, int k)
{
    double lim = pow(10.0, k) - 1;
    double r = round(v / scale);
    if (!(r <= lim))
        r = r != r ? 0 : lim;
    if (r < -lim)
        r = -lim;
    long iv = (long)r;
    *p += sprintf(*p, "%c%0*ld", iv < 0 ? '-' : '+', k, iv < 0 ? -iv : iv);
}

size_t ndi_format_tx_body(const ndi_tracking *tr, char *out, size_t cap)
{
    /* Worst case per handle: 2 + 51 + 16 + 1 = 70 bytes. */
    if (cap < 8 + (size_t)tr->n * 72)
        return 0;
    char *p = out;
    p += sprintf(p, "%02X", tr->n);
    for (int k = 0; k < tr->n; k++) {
        const ndi_handle_data *h = &tr->h[k];
        p += sprintf(p, "%02X", h->handle & 0xFF);
        if (h->status == NDI_HANDLE_DISABLED) {
            if (h->has_frame)
                p += sprintf(p, "DISABLED%08X%08X\n", (unsigned)h->port_status, (unsigned)h->frame);
            else
                p += sprintf(p, "DISABLED\n");
            continue;
        }
        if (h->status == NDI_HANDLE_MISSING) {
            p += sprintf(p, "MISSING");
        } else {
            for (int j = 0; j < 4; j++)
                put_dec(&p, h->q[j], 1e-4, 5);
            for (int j = 0; j < 3; j++)
                put_dec(&p, h->t[j], 1e-2, 6);
            put_dec(&p, h->error, 1e-4, 5);
        }
        p += sprintf(p, "%08X%08X\n", (unsigned)h->port_status, (unsigned)h->frame);
    }
    p += sprintf(p, "%04X", tr->system_status);
    return (size_t)(p - out);
}

static void put_le16(uint8_t *p, unsigned v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static void put_le32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}

static void put_f32(uint8_t *p, double v)
{
    float f = (float)v;
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    put_le32(p, u);
}

size_t ndi_format_bx(const ndi_tracking *tr, uint8_t *out, size_t cap)
{
    if (cap < 6 + 1 + (size_t)tr->n * 42 + 2 + 2)
        return 0;
    uint8_t *b = out + 6;
    size_t i = 0;
    b[i++] = (uint8_t)tr->n;
    for (int k = 0; k < tr->n; k++) {
        const ndi_handle_data *h = &tr->h[k];
        b[i++] = (uint8_t)h->handle;
        b[i++] = (uint8_t)h->status;
        if (h->status == NDI_HANDLE_DISABLED)
            continue;
        if (h->status == NDI_HANDLE_VALID) {
            for (int j = 0; j < 4; j++)
                put_f32(b + i + 4 * (size_t)j, h->q[j]);
            for (int j = 0; j < 3; j++)
                put_f32(b + i + 16 + 4 * (size_t)j, h->t[j]);
            put_f32(b + i + 28, h->error);
            i += 32;
        }
        put_le32(b + i, h->port_status);
        put_le32(b + i + 4, h->frame);
        i += 8;
    }
    put_le16(b + i, tr->system_status);
    i += 2;
    out[0] = 0xC4;
    out[1] = 0xA5;
    put_le16(out + 2, (unsigned)i);
    put_le16(out + 4, ndi_crc16(out, 4));
    put_le16(out + 6 + i, ndi_crc16(b, i));
    return 6 + i + 2;
}

static const int baud_codes[8] = {9600, 14400, 19200, 38400, 57600, 115200, 921600, 1228739};

int ndi_baud_code(int baud)
{
    for (int i = 0; i < 8; i++)
        if (baud_codes[i] == baud)
            return i;
    return -1;
}

int ndi_baud_from_code(int code)
{
    return code >= 0 && code < 8 ? baud_codes[code] : -1;
}
