/*
 * regen-ecu-c: the C template's node on a SocketCAN interface (vcan0, can0, slcan0), the host
 * shim a board port replaces with its CAN driver and timer.
 *
 *   regen-ecu-c --iface vcan0 [--lockstep] [--sessions N]
 *
 * It serves sessions (message set 2.0, docs/board-contract.md "Sessions"): EcuInfo every 20 ms
 * while Idle, Ready or Refused; a PlantSession Start resets the node and says which mode the run
 * is in (lockstep: one step per PlantStep; real time: a step every StepLength on
 * CLOCK_MONOTONIC); End, Abort, LastStep or a silent bench bring it back to Idle, ready for the
 * next run without a restart. --lockstep is accepted for older scripts and changes nothing (the
 * PlantSession says the mode). --sessions N exits after N sessions have ended.
 *
 * One loop: ppoll on the socket until the node's next deadline (regen_node_poll_in_us), every
 * received frame to regen_node_receive, then regen_node_poll; what they return is written at
 * once, in order. The interface's CAN state and error counters (canhealth.h) go to the node when
 * the interface reports them; vcan does not, and then they are 0 (said at start).
 *
 * SIGINT or SIGTERM ends it with a summary on stderr (exit 0); a missing interface is exit 2, a
 * failing socket exit 1.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "canhealth.h"
#include "node.h"
#include "regen_meta.h"

static volatile sig_atomic_t stop_requested;
static unsigned long tx_frames, tx_retries, tx_dropped, error_frames;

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
    int attempt, i;
    memset(&cf, 0, sizeof cf);
    cf.can_id = f->id;
    cf.can_dlc = f->len;
    for (i = 0; i < f->len && i < 8; i++) {
        cf.data[i] = (__u8)(f->data[i] & 0xFFu);
    }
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

/* Reads one frame without blocking: 1 a data frame, 2 an error frame (health updated), 0 nothing
 * or a frame the node does not take (remote, extended), -1 error. */
static int read_frame(int fd, regen_frame_t *f, canhealth_t *health)
{
    struct can_frame cf;
    ssize_t n = recv(fd, &cf, sizeof cf, MSG_DONTWAIT);
    int i;
    if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) {
            return 0;
        }
        perror("regen-ecu-c: recv");
        return -1;
    }
    if (n != (ssize_t)sizeof cf) {
        return 0;
    }
    if (canhealth_error_frame(&cf, health)) {
        error_frames++;
        return 2;
    }
    if ((cf.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG)) || cf.can_dlc > 8) {
        return 0;
    }
    f->id = (uint16_t)(cf.can_id & CAN_SFF_MASK);
    f->len = cf.can_dlc;
    for (i = 0; i < 8; i++) {
        f->data[i] = cf.data[i];
    }
    return 1;
}

static int open_can(const char *iface, int *ifindex)
{
    struct sockaddr_can addr;
    struct ifreq ifr;
    can_err_mask_t errs = CAN_ERR_CRTL | CAN_ERR_BUSOFF | CAN_ERR_RESTARTED | CAN_ERR_CNT;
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
    (void)setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &errs, sizeof errs);
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    if (bind(fd, (struct sockaddr *)&addr, sizeof addr) < 0) {
        fprintf(stderr, "regen-ecu-c: cannot bind %s (%s)\n", iface, strerror(errno));
        close(fd);
        return -1;
    }
    *ifindex = ifr.ifr_ifindex;
    return fd;
}

static const char *state_name(regen_session_state_t s)
{
    switch (s) {
    case REGEN_SESSION_READY: return "Ready";
    case REGEN_SESSION_RUNNING: return "Running";
    case REGEN_SESSION_REFUSED: return "Refused";
    default: return "Idle";
    }
}

static void print_rx(const char *what, const regen_rx_counters_t *c, uint32_t steps, uint32_t saturated)
{
    fprintf(stderr,
            "regen-ecu-c: %s: %lu steps; received ok %lu, lost %lu, repeated %lu, wrong sequence %lu, wrong CRC %lu, "
            "wrong length %lu, unknown id %lu, timeouts %lu; %lu commands saturated\n",
            what, (unsigned long)steps, (unsigned long)(c->ok + c->ok_some_lost), (unsigned long)c->lost_frames,
            (unsigned long)c->repeated, (unsigned long)c->wrong_sequence, (unsigned long)c->wrong_crc,
            (unsigned long)c->wrong_length, (unsigned long)c->unknown_id, (unsigned long)c->timeouts,
            (unsigned long)saturated);
}

/* Says what changed in the node's session state (stderr, one line each). */
static void report_transition(const regen_node_t *node, regen_session_state_t *was)
{
    regen_session_state_t now = regen_node_session_state(node);
    const regen_session_t *s = &node->session;
    if (now == *was) {
        return;
    }
    if (now == REGEN_SESSION_READY) {
        fprintf(stderr, "regen-ecu-c: session %u joined: %s, step %lu us\n", s->echo,
                s->current.lockstep ? "lockstep" : "real time", (unsigned long)s->current.step_us);
    } else if (now == REGEN_SESSION_REFUSED) {
        static const char *why[] = {"", "session protocol", "message set", "step length"};
        fprintf(stderr, "regen-ecu-c: session %u refused (%s: it asked for protocol %u.%u, message set %u.%u, step %lu us; "
                        "this node speaks %u.x and %u.x)\n",
                s->echo, why[s->last_refusal], s->current.protocol_major, s->current.protocol_minor,
                s->current.msg_set_major, s->current.msg_set_minor, (unsigned long)s->current.step_us,
                REGEN_PROTOCOL_MAJOR, (unsigned)REGEN_MSG_SET_MAJOR);
    } else if (now == REGEN_SESSION_RUNNING) {
        fprintf(stderr, "regen-ecu-c: session %u running\n", s->echo);
    } else if (*was == REGEN_SESSION_RUNNING || *was == REGEN_SESSION_READY) {
        char what[80];
        snprintf(what, sizeof what, "session %u ended (%s -> Idle; %lu bench-lost ends so far)", s->echo,
                 state_name(*was), (unsigned long)s->counters.bench_lost);
        print_rx(what, &node->run.sup.counters, node->run.steps, node->run.encode_saturated);
    }
    *was = now;
}

int main(int argc, char **argv)
{
    const char *iface = NULL;
    long sessions_max = 0;
    int i, fd, ifindex = 0, rc = 0, reported;
    static regen_node_t node;
    struct sigaction sa;
    canhealth_t health;
    regen_bus_health_t bh;
    regen_session_state_t state = REGEN_SESSION_IDLE;
    regen_rx_counters_t tot;

    for (i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--iface") == 0 && i + 1 < argc) {
            iface = argv[++i];
        } else if (strcmp(argv[i], "--lockstep") == 0) {
            /* the PlantSession says the mode */
        } else if (strcmp(argv[i], "--sessions") == 0 && i + 1 < argc) {
            sessions_max = atol(argv[++i]);
        } else {
            iface = NULL;
            break;
        }
    }
    if (iface == NULL || sessions_max < 0) {
        fprintf(stderr, "usage: regen-ecu-c --iface IFACE [--lockstep] [--sessions N]\n");
        return 2;
    }
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal; /* no SA_RESTART: ppoll returns EINTR */
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    (void)prctl(PR_SET_TIMERSLACK, 1UL); /* real-time steps on time, not 50 us late */
    fd = open_can(iface, &ifindex);
    if (fd < 0) {
        return 2;
    }
    regen_node_init(&node, &REGEN_CAL_DEFAULT);
    memset(&health, 0, sizeof health);
    reported = canhealth_query(ifindex, &health);
    fprintf(stderr, "regen-ecu-c: C template node on %s, session protocol %u.%u, message set %u.%u; %s\n", iface,
            REGEN_PROTOCOL_MAJOR, REGEN_PROTOCOL_MINOR, (unsigned)REGEN_MSG_SET_MAJOR, (unsigned)REGEN_MSG_SET_MINOR,
            reported > 0 ? "CAN state and error counters from the interface"
                         : "the interface reports no CAN state or error counters (vcan is no CAN controller): "
                           "CanBusState and EcuInfo TEC/REC are 0 unless error frames say otherwise");
    for (;;) {
        struct pollfd p = {fd, POLLIN, 0};
        struct timespec timeout;
        regen_frames_t out;
        uint32_t wait_us;
        int r;
        if (stop_requested) {
            break;
        }
        wait_us = regen_node_poll_in_us(&node, monotonic_us());
        timeout.tv_sec = (time_t)(wait_us / 1000000u);
        timeout.tv_nsec = (long)(wait_us % 1000000u) * 1000L;
        r = ppoll(&p, 1, &timeout, NULL);
        if (r < 0 && errno != EINTR) {
            perror("regen-ecu-c: ppoll");
            rc = 1;
            break;
        }
        if (r > 0) {
            regen_frame_t f;
            int got;
            while ((got = read_frame(fd, &f, &health)) != 0) {
                if (got < 0) {
                    rc = 1;
                    break;
                }
                if (got == 2) {
                    canhealth_to_node(&health, &bh);
                    regen_node_set_bus_health(&node, &bh);
                    continue;
                }
                regen_node_receive(&node, monotonic_us(), &f, &out);
                if (send_all(fd, &out) != 0) {
                    rc = 1;
                    break;
                }
                report_transition(&node, &state);
            }
            if (rc) {
                break;
            }
        }
        {
            regen_session_state_t before = regen_node_session_state(&node);
            uint32_t now = monotonic_us();
            /* Outside a session, the interface's counters are read for each EcuInfo (50 Hz). */
            if (before != REGEN_SESSION_RUNNING && reported > 0 && regen_node_poll_in_us(&node, now) == 0 &&
                canhealth_query(ifindex, &health) > 0) {
                canhealth_to_node(&health, &bh);
                regen_node_set_bus_health(&node, &bh);
            }
            regen_node_poll(&node, now, &out);
            if (send_all(fd, &out) != 0) {
                rc = 1;
                break;
            }
            report_transition(&node, &state);
        }
        if (sessions_max > 0 && node.session.counters.ended >= (uint32_t)sessions_max) {
            break;
        }
    }
    tot = regen_node_rx_totals(&node);
    fprintf(stderr,
            "regen-ecu-c: %lu sessions joined, %lu refused, %lu ended (%lu with the bench lost); %lu PlantStep ticks "
            "repeated, %lu out of sequence, %lu outside a session; %lu session/step frames rejected; sent %lu frames "
            "(%lu retried, %lu dropped); %lu error frames\n",
            (unsigned long)node.session.counters.sessions, (unsigned long)node.session.counters.refused,
            (unsigned long)node.session.counters.ended, (unsigned long)node.session.counters.bench_lost,
            (unsigned long)node.session.counters.repeated_steps, (unsigned long)node.session.counters.out_of_sequence_steps,
            (unsigned long)node.session.counters.steps_outside_session, (unsigned long)node.rejected_events, tx_frames,
            tx_retries, tx_dropped, error_frames);
    print_rx("all sessions", &tot, node.steps_total + node.run.steps,
             node.encode_saturated_total + node.run.encode_saturated);
    close(fd);
    return rc == 0 ? 0 : 1;
}
