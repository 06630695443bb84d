/* The C baseline of the two-process lockstep over SocketCAN (issue 12): what a per-step exchange
 * of the bench's frames costs when nothing but the kernel is in the way.
 *
 *   vcan-pingpong [-b] [-s] [-n STEPS] IFACE
 *
 * Forks into a plant and an ECU, each with its own CAN_RAW socket on IFACE (a taskset before it
 * pins both to the same CPUs; -s puts the plant on CPU 0 and the ECU on CPU 1). Per step the plant sends what hilbench sends in lockstep — PlantFast every step,
 * PlantChassis/Driver/Battery/Bms every 10th, PlantStatus every 100th, then the PlantStep tick —
 * and waits for the EcuFast that echoes the step; the ECU reads until the tick and answers with
 * EcuBrake every 10th step, EcuStatus every 20th and EcuFast last, every step, as regen-ecu does. Payloads
 * are the DBC's lengths; only the tick's step and EcuFast's echo are read. No clock is read in
 * the loop: one before, one after.
 *
 * Plain (the default): one write() per frame, one read() per frame, as most C nodes are written.
 * -b: the step's frames in one sendmmsg(), received with recvmmsg(MSG_WAITFORONE).
 * Prints: steps, frames each way, wall µs per step. Exit 0, or 1 with what went wrong. */
#define _GNU_SOURCE
#include <errno.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sched.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

enum { PLANT_FAST = 0x80, PLANT_STEP = 0x81, ECU_FAST = 0x100, ECU_BRAKE = 0x110, ECU_STATUS = 0x120 };
enum { BATCH = 16 };

static void pin(int cpu) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    if (sched_setaffinity(0, sizeof set, &set) < 0) { perror("sched_setaffinity"); exit(1); }
}

static int open_can(const char *iface) {
    int s = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (s < 0) { perror("socket(PF_CAN)"); exit(1); }
    struct sockaddr_can addr = { .can_family = AF_CAN, .can_ifindex = (int)if_nametoindex(iface) };
    if (addr.can_ifindex == 0) { fprintf(stderr, "vcan-pingpong: no interface %s\n", iface); exit(1); }
    int rcvbuf = 1 << 20;
    setsockopt(s, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    if (bind(s, (struct sockaddr *)&addr, sizeof addr) < 0) { perror("bind"); exit(1); }
    return s;
}

static struct can_frame frame(canid_t id, uint8_t len, uint8_t b0) {
    struct can_frame f;
    memset(&f, 0, sizeof f);
    f.can_id = id;
    f.can_dlc = len;
    f.data[0] = b0;
    return f;
}

/* Points the first n messages of m, through v, at the frames f[0..n). */
static void point_at(struct mmsghdr *m, struct iovec *v, struct can_frame *f, int n) {
    memset(m, 0, sizeof *m * (size_t)n);
    for (int i = 0; i < n; i++) {
        v[i].iov_base = &f[i];
        v[i].iov_len = sizeof f[i];
        m[i].msg_hdr.msg_iov = &v[i];
        m[i].msg_hdr.msg_iovlen = 1;
    }
}

/* Sends n frames: one write() each, or one sendmmsg(). */
static void send_frames(int s, struct can_frame *f, int n, int batch) {
    if (!batch) {
        for (int i = 0; i < n; i++)
            if (write(s, &f[i], sizeof f[i]) != (ssize_t)sizeof f[i]) { perror("write"); exit(1); }
        return;
    }
    struct mmsghdr m[BATCH];
    struct iovec v[BATCH];
    point_at(m, v, f, n);
    for (int done = 0; done < n;) {
        int r = sendmmsg(s, m + done, (unsigned)(n - done), 0);
        if (r < 0) { perror("sendmmsg"); exit(1); }
        done += r;
    }
}

/* Receives at least one frame into f (up to BATCH): one read(), or one recvmmsg(). */
static int recv_frames(int s, struct can_frame *f, int batch) {
    if (!batch) {
        if (read(s, &f[0], sizeof f[0]) != (ssize_t)sizeof f[0]) { perror("read"); exit(1); }
        return 1;
    }
    struct mmsghdr m[BATCH];
    struct iovec v[BATCH];
    point_at(m, v, f, BATCH);
    int r = recvmmsg(s, m, BATCH, MSG_WAITFORONE, NULL);
    if (r <= 0) { perror("recvmmsg"); exit(1); }
    return r;
}

static void ecu(int s, int batch, int ready_fd) {
    struct can_frame in[BATCH], out[3];
    if (write(ready_fd, "r", 1) != 1) exit(1);
    close(ready_fd);
    for (uint32_t k = 0;;) {
        int n = recv_frames(s, in, batch);
        for (int i = 0; i < n; i++) {
            if (in[i].can_id != PLANT_STEP) continue;
            uint32_t step = (uint32_t)in[i].data[0] | (uint32_t)in[i].data[1] << 8 | (uint32_t)in[i].data[2] << 16;
            int m = 0;
            if (k % 10 == 0) out[m++] = frame(ECU_BRAKE, 6, 0);
            if (k % 20 == 0) out[m++] = frame(ECU_STATUS, 8, 0);
            out[m++] = frame(ECU_FAST, 8, (uint8_t)step); /* last, as regen-ecu: it closes the step */
            send_frames(s, out, m, batch);
            k++;
            if (in[i].data[3] == 1) exit(0); /* the last step */
        }
    }
}

int main(int argc, char **argv) {
    int batch = 0, split = 0, opt;
    long steps = 20000;
    while ((opt = getopt(argc, argv, "bsn:")) != -1) {
        if (opt == 'b') batch = 1;
        else if (opt == 's') split = 1;
        else if (opt == 'n') steps = strtol(optarg, NULL, 10);
        else { fprintf(stderr, "usage: vcan-pingpong [-b] [-s] [-n STEPS] IFACE\n"); return 1; }
    }
    if (optind + 1 != argc || steps <= 0) { fprintf(stderr, "usage: vcan-pingpong [-b] [-s] [-n STEPS] IFACE\n"); return 1; }
    const char *iface = argv[optind];
    int s = open_can(iface); /* the plant's socket exists before the ECU's first answer */
    int ready[2];
    if (pipe(ready) < 0) { perror("pipe"); return 1; }
    pid_t child = fork();
    if (child < 0) { perror("fork"); return 1; }
    if (child == 0) {
        if (split) pin(1);
        close(s);
        close(ready[0]);
        ecu(open_can(iface), batch, ready[1]);
    }
    if (split) pin(0);
    close(ready[1]);
    char c;
    if (read(ready[0], &c, 1) != 1) { fprintf(stderr, "vcan-pingpong: the ECU did not start\n"); return 1; }
    struct can_frame out[7], in[BATCH];
    long sent = 0, received = 0;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long k = 0; k < steps; k++) {
        int n = 0;
        out[n++] = frame(PLANT_FAST, 8, 0);
        if (k % 10 == 0)
            for (canid_t id = 0x90; id <= 0x93; id++) out[n++] = frame(id, id == 0x91 ? 5 : id == 0x93 ? 7 : 8, 0);
        if (k % 100 == 0) out[n++] = frame(0xA0, 8, 0);
        struct can_frame tick = frame(PLANT_STEP, 6, (uint8_t)k);
        tick.data[1] = (uint8_t)(k >> 8);
        tick.data[2] = (uint8_t)(k >> 16);
        tick.data[3] = k + 1 == steps;
        out[n++] = tick;
        send_frames(s, out, n, batch);
        sent += n;
        for (int answered = 0; !answered;) {
            int r = recv_frames(s, in, batch);
            received += r;
            for (int i = 0; i < r; i++) answered |= in[i].can_id == ECU_FAST && in[i].data[0] == (uint8_t)k;
        }
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    int status = 0;
    waitpid(child, &status, 0);
    double us = ((double)(t1.tv_sec - t0.tv_sec) * 1e6 + (double)(t1.tv_nsec - t0.tv_nsec) / 1e3) / (double)steps;
    printf("vcan-pingpong %s: %ld steps, %ld frames out, %ld back, %.1f us per step (%.2fx real time at 1 ms)\n",
           batch ? "batched" : "plain", steps, sent, received, us, 1000.0 / us);
    return WIFEXITED(status) && WEXITSTATUS(status) == 0 ? 0 : 1;
}
