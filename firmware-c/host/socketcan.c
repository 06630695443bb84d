/*
 * regen-ecu-c: the C template's node on a SocketCAN interface (vcan0, can0, slcan0), the host
 * shim a board port replaces with its CAN driver and timer.
 *
 *   regen-ecu-c --iface vcan0 [--lockstep] [--step-ms N]
 *
 * Lockstep: a heartbeat every 20 ms until the first PlantStep, then one step per PlantStep with
 * EcuFast last. Free-running: a step every N ms on CLOCK_MONOTONIC (timerfd). SIGINT or SIGTERM
 * ends it with a summary on stderr (exit 0); a missing interface is exit 2, a failing link exit 1.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/timerfd.h>
#include <time.h>
#include <unistd.h>

#include "node.h"
#include "regen_meta.h"

static volatile sig_atomic_t stop_requested;
static unsigned long tx_frames, tx_retries, tx_dropped;

static void on_signal(int sig)
{
    (void)sig;
    stop_requested = 1;
}

static uint32_t monotonic_us(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (uint32_t)((uint64_t)t.tv_sec * 1000000u + (uint64_t)t.tv_nsec / 1000u);
}

/* A full transmit queue (ENOBUFS on vcan and real interfaces alike) waits for room, a little. */
static int send_frame(int fd, const regen_frame_t *f)
{
    struct can_frame cf;
    int attempt;
    memset(&cf, 0, sizeof cf);
    cf.can_id = f->id;
    cf.can_dlc = f->len;
    memcpy(cf.data, f->data, f->len);
    for (attempt = 0; attempt < 100; attempt++) {
        if (write(fd, &cf, sizeof cf) == (ssize_t)sizeof cf) {
            tx_frames++;
            return 0;
        }
        if (errno != ENOBUFS && errno != EAGAIN && errno != EINTR) {
            perror("regen-ecu-c: write");
            return -1;
        }
        tx_retries++;
        {
            struct pollfd p = {fd, POLLOUT, 0};
            (void)poll(&p, 1, 10);
        }
    }
    tx_dropped++;
    return 0;
}

static int send_all(int fd, const regen_frames_t *out)
{
    uint8_t i;
    for (i = 0; i < out->count; i++) {
        if (send_frame(fd, &out->frame[i]) != 0) {
            return -1;
        }
    }
    return 0;
}

/* Reads one frame; 1 read, 0 nothing (non-blocking), -1 error. Skips error and extended frames. */
static int read_frame(int fd, regen_frame_t *f, int flags)
{
    struct can_frame cf;
    ssize_t n = recv(fd, &cf, sizeof cf, flags);
    if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) {
            return 0;
        }
        perror("regen-ecu-c: recv");
        return -1;
    }
    if (n != (ssize_t)sizeof cf || (cf.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) || cf.can_dlc > 8) {
        return 0;
    }
    f->id = (uint16_t)(cf.can_id & CAN_SFF_MASK);
    f->len = cf.can_dlc;
    memcpy(f->data, cf.data, 8);
    return 1;
}

static int open_can(const char *iface)
{
    struct sockaddr_can addr;
    struct ifreq ifr;
    int fd = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (fd < 0) {
        fprintf(stderr, "regen-ecu-c: no SocketCAN here (%s)\n", strerror(errno));
        return -1;
    }
    memset(&ifr, 0, sizeof ifr);
    strncpy(ifr.ifr_name, iface, IFNAMSIZ - 1);
    if (ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
        fprintf(stderr, "regen-ecu-c: no interface %s (%s)\n", iface, strerror(errno));
        close(fd);
        return -1;
    }
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    if (bind(fd, (struct sockaddr *)&addr, sizeof addr) < 0) {
        fprintf(stderr, "regen-ecu-c: cannot bind %s (%s)\n", iface, strerror(errno));
        close(fd);
        return -1;
    }
    return fd;
}

static int run_lockstep(int fd, regen_node_t *node)
{
    for (;;) {
        struct pollfd p = {fd, POLLIN, 0};
        regen_frame_t f;
        regen_frames_t out;
        uint32_t k;
        int r;
        if (stop_requested) {
            return 0;
        }
        /* Until step 0 arrives, a heartbeat every EcuStatus cycle says this node is on the bus. */
        r = poll(&p, 1, node->steps == 0 ? (int)REGEN_ECU_STATUS_CYCLE_MS : -1);
        if (r < 0 && errno != EINTR) {
            perror("regen-ecu-c: poll");
            return -1;
        }
        if (r == 0 && node->steps == 0) {
            regen_frame_t hb;
            regen_node_heartbeat(node, &hb);
            if (send_frame(fd, &hb) != 0) {
                return -1;
            }
            continue;
        }
        if (r <= 0) {
            continue;
        }
        r = read_frame(fd, &f, 0);
        if (r < 0) {
            return -1;
        }
        if (r == 1 && regen_node_on_frame(node, regen_node_lockstep_clock_us(node), &f, &k)) {
            regen_node_lockstep_step(node, k, &out);
            if (send_all(fd, &out) != 0) {
                return -1;
            }
        }
    }
}

static int run_free(int fd, regen_node_t *node)
{
    int tfd = timerfd_create(CLOCK_MONOTONIC, 0);
    struct itimerspec period;
    uint32_t start = monotonic_us();
    if (tfd < 0) {
        perror("regen-ecu-c: timerfd");
        return -1;
    }
    memset(&period, 0, sizeof period);
    period.it_interval.tv_nsec = (long)node->step_us * 1000L;
    period.it_value.tv_nsec = (long)node->step_us * 1000L;
    timerfd_settime(tfd, 0, &period, NULL);
    for (;;) {
        struct pollfd p[2] = {{fd, POLLIN, 0}, {tfd, POLLIN, 0}};
        if (stop_requested) {
            close(tfd);
            return 0;
        }
        if (poll(p, 2, -1) < 0) {
            if (errno == EINTR) {
                continue;
            }
            perror("regen-ecu-c: poll");
            close(tfd);
            return -1;
        }
        if (p[0].revents & POLLIN) {
            regen_frame_t f;
            uint32_t k;
            int r;
            while ((r = read_frame(fd, &f, MSG_DONTWAIT)) == 1) {
                (void)regen_node_on_frame(node, monotonic_us() - start, &f, &k);
            }
            if (r < 0) {
                close(tfd);
                return -1;
            }
        }
        if (p[1].revents & POLLIN) {
            uint64_t expirations = 0;
            if (read(tfd, &expirations, sizeof expirations) == (ssize_t)sizeof expirations) {
                /* Missed periods run at once (a burst), as the Rust node does. */
                while (expirations-- > 0) {
                    regen_frames_t out;
                    regen_node_tick(node, monotonic_us() - start, &out);
                    if (send_all(fd, &out) != 0) {
                        close(tfd);
                        return -1;
                    }
                }
            }
        }
    }
}

int main(int argc, char **argv)
{
    const char *iface = NULL;
    int lockstep = 0, step_ms = 1, i, fd, rc;
    regen_node_t node;
    struct sigaction sa;
    const regen_supervisor_t *s;

    for (i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--iface") == 0 && i + 1 < argc) {
            iface = argv[++i];
        } else if (strcmp(argv[i], "--lockstep") == 0) {
            lockstep = 1;
        } else if (strcmp(argv[i], "--step-ms") == 0 && i + 1 < argc) {
            step_ms = atoi(argv[++i]);
        } else {
            fprintf(stderr, "usage: regen-ecu-c --iface IFACE [--lockstep] [--step-ms 1..10]\n");
            return 2;
        }
    }
    if (iface == NULL || step_ms < 1 || step_ms > 10) {
        fprintf(stderr, "usage: regen-ecu-c --iface IFACE [--lockstep] [--step-ms 1..10]\n");
        return 2;
    }
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal; /* no SA_RESTART: poll returns EINTR */
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    fd = open_can(iface);
    if (fd < 0) {
        return 2;
    }
    regen_node_init(&node, &REGEN_CAL_DEFAULT, (uint32_t)step_ms * 1000u);
    fprintf(stderr, "regen-ecu-c: C template node on %s, %s\n", iface,
            lockstep ? "lockstep" : "free-running");
    rc = lockstep ? run_lockstep(fd, &node) : run_free(fd, &node);
    s = &node.sup;
    fprintf(stderr,
            "regen-ecu-c: %lu steps; sent %lu frames (%lu retried, %lu dropped); received ok %lu, lost %lu, "
            "repeated %lu, wrong sequence %lu, wrong CRC %lu, wrong length %lu, unknown id %lu, timeouts %lu; "
            "%lu commands saturated\n",
            (unsigned long)node.steps, tx_frames, tx_retries, tx_dropped,
            (unsigned long)(s->counters.ok + s->counters.ok_some_lost), (unsigned long)s->counters.lost_frames,
            (unsigned long)s->counters.repeated, (unsigned long)s->counters.wrong_sequence,
            (unsigned long)s->counters.wrong_crc, (unsigned long)s->counters.wrong_length,
            (unsigned long)s->counters.unknown_id, (unsigned long)s->counters.timeouts,
            (unsigned long)node.encode_saturated);
    close(fd);
    return rc == 0 ? 0 : 1;
}
