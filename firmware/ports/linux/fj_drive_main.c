/*
 * fj-drive: the flexjoint drive on Linux SocketCAN (the HIL/SIL executable).
 *
 * This file is the Linux port of the drive's HAL: a raw CAN socket with kernel filters for the
 * node's IDs, the monotonic clock, signals, and the loop that waits on them. The port's logic
 * without its system calls (the command line, the receive path, a period's bookkeeping and
 * statistics) is fj_linux.c, which the fuzzers drive. Everything else (state machine, watchdog,
 * parameter service, the law) is firmware/drive and firmware/core, exactly as on an MCU. As a
 * board, it starts with the firmware's default parameters and is configured over CAN (ParamRequest
 * while DISABLED, as flexjoint hil does); only the node id is given on the command line.
 *
 * Three ways to clock the control loop:
 *   --realtime (default) sensor-synchronous: a period runs as soon as a Sensor frame arrives (as a
 *                        drive runs its loop from the ADC interrupt), with an absolute-deadline
 *                        fallback (ppoll up to the deadline on CLOCK_MONOTONIC) so that a silent
 *                        bus still ticks and trips the watchdog;
 *   --free-running       a fixed-rate loop on absolute deadlines only;
 *   --lockstep           one period per Sync frame: the emulator owns time, and a period is the
 *                        emulator's. A Sensor frame after another with no Sync between them is a
 *                        period of the host's without its Sync, one fj_drive_sync_missed()
 *                        (fj_linux_drain), whatever the wall clock did; --sync-timeout-periods of
 *                        them in a row while ENABLED latch SYNC_TIMEOUT. Against total silence (the
 *                        host died) the drive's clock is the backstop: each FJ_LINUX_SYNC_SILENCE_NS
 *                        without a Sensor or Sync frame counts one more (fj_linux_sync_timer),
 *                        re-armed from when it was seen, so a stall of the drive counts one.
 *                        A wake-up is fj_linux_lockstep: three system calls a period, the drive
 *                        SCHED_BATCH so that a period's frames come to it together.
 * The real-time modes run SCHED_FIFO.
 *
 * The board's limits (fj_drive_limits_t: the supply, the largest sensor timeout and rate, the Sync
 * timeout) come from the command line, never from the bus.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/prctl.h>
#include <sys/random.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/time.h>
#include <time.h>
#include <unistd.h>

#include "fj_drive.h"
#include "fj_drive_config.h"
#include "fj_linux.h"
#include "fj_params.h"

static volatile sig_atomic_t stop_requested;

static void on_signal(int sig)
{
    (void)sig;
    stop_requested = 1;
}

static uint64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000000ULL + (uint64_t)ts.tv_nsec;
}

/* Reads fd to its end into buf (at most cap bytes); the count, or -1 (errno). */
static ssize_t read_to_end(int fd, uint8_t *buf, size_t cap)
{
    size_t got = 0U;
    while (got < cap) {
        const ssize_t n = read(fd, buf + got, cap - got);
        if (n < 0 && errno == EINTR) {
            continue;
        }
        if (n < 0) {
            return -1;
        }
        if (n == 0) {
            break;
        }
        got += (size_t)n;
    }
    return (ssize_t)got;
}

/* The key from fd (open, read to its end, closed here): a regular file that neither group nor
 * others can access, or a pipe (--key-fd: a parent hands the key over without a file, so nothing
 * of it stays on disk), of exactly 16 bytes; 0, or -1 with one line on err ("fj-drive: OPT: ..."). */
static int read_key_fd(int fd, const char *what, uint8_t key[FJ_SIPHASH_KEY_BYTES], FILE *err)
{
    struct stat st;
    const char *bad = NULL;
    uint8_t buf[FJ_SIPHASH_KEY_BYTES + 1U];
    if (fstat(fd, &st) != 0) {
        bad = strerror(errno);
    } else if (!S_ISREG(st.st_mode) && !S_ISFIFO(st.st_mode)) {
        bad = "neither a regular file nor a pipe";
    } else if (S_ISREG(st.st_mode) && ((st.st_mode & 077U) != 0U)) {
        bad = "readable or writable by others than its owner (chmod 600 it)";
    } else {
        const ssize_t got = read_to_end(fd, buf, sizeof buf);
        if (got < 0) {
            bad = strerror(errno);
        } else if (got != (ssize_t)FJ_SIPHASH_KEY_BYTES) {
            bad = "a key holds exactly 16 bytes";
        }
    }
    (void)close(fd);
    if (bad != NULL) {
        (void)fprintf(err, "fj-drive: %s: %s\n", what, bad);
        memset(buf, 0, sizeof buf);
        return -1;
    }
    memcpy(key, buf, FJ_SIPHASH_KEY_BYTES);
    memset(buf, 0, sizeof buf);
    return 0;
}

/* The key of --key FILE (not followed through a symbolic link) or --key-fd N; 0, or -1 with one
 * line on err. */
static int read_key(const fj_linux_options_t *o, uint8_t key[FJ_SIPHASH_KEY_BYTES], FILE *err)
{
    char what[96];
    if (o->key_path == NULL) {
        (void)snprintf(what, sizeof what, "--key-fd %d", o->key_fd);
        return read_key_fd(o->key_fd, what, key, err);
    }
    (void)snprintf(what, sizeof what, "--key %s", o->key_path);
    const int fd = open(o->key_path, O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
    if (fd < 0) {
        (void)fprintf(err, "fj-drive: %s: %s\n", what, strerror(errno));
        return -1;
    }
    return read_key_fd(fd, what, key, err);
}

/* ---- CAN ---- */

static int open_can(const char *iface, uint8_t node)
{
    const int s = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (s < 0) {
        fprintf(stderr, "fj-drive: socket(PF_CAN): %s (no SocketCAN here? tools/vcan-run runs in a UML guest)\n",
                strerror(errno));
        return -1;
    }
    struct ifreq ifr;
    memset(&ifr, 0, sizeof ifr);
    snprintf(ifr.ifr_name, sizeof ifr.ifr_name, "%s", iface);
    if (ioctl(s, SIOCGIFINDEX, &ifr) < 0) {
        fprintf(stderr, "fj-drive: no CAN interface %s: %s\n", iface, strerror(errno));
        close(s);
        return -1;
    }
    /* CAN FD frames too (the secured frames: 12 bytes); classic ones still come as CAN_MTU reads. */
    const int fd_frames = 1;
    if (setsockopt(s, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &fd_frames, sizeof fd_frames) != 0) {
        fprintf(stderr, "fj-drive: CAN_RAW_FD_FRAMES: %s (a kernel without CAN FD?)\n", strerror(errno));
        close(s);
        return -1;
    }
    /* Lockstep's blocking reads wait at most FJ_LINUX_RECV_WAIT_NS (socket_recv with wait): one
     * setting, not one a period. */
    const struct timeval rcvtimeo = {0, (suseconds_t)(FJ_LINUX_RECV_WAIT_NS / 1000U)};
    if (setsockopt(s, SOL_SOCKET, SO_RCVTIMEO, &rcvtimeo, sizeof rcvtimeo) != 0) {
        fprintf(stderr, "fj-drive: SO_RCVTIMEO: %s\n", strerror(errno));
        close(s);
        return -1;
    }
    /* Kernel filter: standard data frames of this node only (ID = node << 5 | cmd). */
    struct can_filter filter;
    filter.can_id = (canid_t)node << FJ_PROTO_NODE_SHIFT;
    filter.can_mask = (canid_t)(0x7E0U | CAN_EFF_FLAG | CAN_RTR_FLAG);
    setsockopt(s, SOL_CAN_RAW, CAN_RAW_FILTER, &filter, sizeof filter);
    struct sockaddr_can addr;
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    if (bind(s, (struct sockaddr *)&addr, sizeof addr) < 0) {
        fprintf(stderr, "fj-drive: bind %s: %s\n", iface, strerror(errno));
        close(s);
        return -1;
    }
    return s;
}

/* Points msg[i] at the single buffer f[i], for sendmmsg/recvmmsg: CANFD_MTU bytes (a read of a
 * classic frame returns CAN_MTU), or for sending a classic frame (no CANFD_FDF) CAN_MTU. */
static void mmsg_init(struct canfd_frame *f, struct iovec *iov, struct mmsghdr *msg, size_t n, bool sending)
{
    memset(msg, 0, n * sizeof msg[0]);
    for (size_t i = 0U; i < n; i++) {
        iov[i].iov_base = &f[i];
        iov[i].iov_len = (sending && ((f[i].flags & CANFD_FDF) == 0U)) ? CAN_MTU : CANFD_MTU;
        msg[i].msg_hdr.msg_iov = &iov[i];
        msg[i].msg_hdr.msg_iovlen = 1;
    }
}

/* ---- the port's I/O (fj_linux_io_t) on the socket, and the loop's other system calls ----
 *
 * Each system call of the loop goes through these functions, which count it (syscalls: the
 * statistics' "syscalls", so that the cost of a period is measured, not claimed). */

typedef struct {
    int s;
    uint64_t syscalls; /* the loop's system calls so far */
} socket_io_t;

/* Every pending frame, up to max, in one recvmmsg: non-blocking, or with wait blocking for the first
 * (MSG_WAITFORONE) up to the socket's receive timeout (FJ_LINUX_RECV_WAIT_NS, set in open_can). */
static int socket_recv(void *ctx, struct canfd_frame *f, unsigned int *len, unsigned int max, bool wait)
{
    socket_io_t *io = ctx;
    struct iovec iov[FJ_LINUX_RX_BATCH];
    struct mmsghdr msg[FJ_LINUX_RX_BATCH];
    const unsigned int n = (max < FJ_LINUX_RX_BATCH) ? max : FJ_LINUX_RX_BATCH;
    mmsg_init(f, iov, msg, n, false);
    io->syscalls++;
    const int got = recvmmsg(io->s, msg, n, wait ? MSG_WAITFORONE : MSG_DONTWAIT, NULL);
    for (int i = 0; i < got; i++) {
        len[i] = msg[i].msg_len;
    }
    return got;
}

/* All frames of one call in one system call (sendmmsg): inside a UML guest each system call
 * costs about 20 us, a sizeable share of a 1 ms period. */
static int socket_send(void *ctx, const struct canfd_frame *f, unsigned int n)
{
    socket_io_t *io = ctx;
    struct canfd_frame copy[FJ_DRIVE_MAX_TX];
    struct iovec iov[FJ_DRIVE_MAX_TX];
    struct mmsghdr msg[FJ_DRIVE_MAX_TX];
    const unsigned int count = (n < FJ_DRIVE_MAX_TX) ? n : FJ_DRIVE_MAX_TX;
    memcpy(copy, f, count * sizeof f[0]);
    mmsg_init(copy, iov, msg, count, true);
    io->syscalls++;
    return sendmmsg(io->s, msg, count, 0);
}

static uint64_t socket_now_ns(void *ctx)
{
    socket_io_t *io = ctx;
    io->syscalls++; /* no vDSO in a UML guest: a system call there */
    return now_ns();
}

/* A challenge's nonce from the kernel's RNG (getrandom); never repeated in practice (2^-32 a pair). */
static uint32_t socket_nonce(void *ctx)
{
    socket_io_t *io = ctx;
    uint32_t nonce = 0U;
    io->syscalls++;
    if (getrandom(&nonce, sizeof nonce, 0U) != (ssize_t)sizeof nonce) {
        nonce = (uint32_t)now_ns(); /* never on Linux >= 3.17 with a seeded pool */
    }
    return nonce;
}

static struct timespec ts_of(uint64_t ns)
{
    struct timespec t;
    t.tv_sec = (time_t)(ns / 1000000000ULL);
    t.tv_nsec = (long)(ns % 1000000000ULL);
    return t;
}

/* Waits up to timeout_ns for a frame (ppoll; a signal ends it early): whether one is there. */
static bool socket_wait(void *ctx, uint64_t timeout_ns)
{
    socket_io_t *io = ctx;
    struct pollfd pfd = {io->s, POLLIN, 0};
    const struct timespec left = ts_of(timeout_ns);
    io->syscalls++;
    return ppoll(&pfd, 1, &left, NULL) > 0;
}

/* Sleeps until at (absolute, CLOCK_MONOTONIC; a signal ends it early). */
static void socket_sleep_until(socket_io_t *io, uint64_t at)
{
    const struct timespec t = ts_of(at);
    io->syscalls++;
    (void)clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &t, NULL);
}

/* The control loop. In lockstep each wake-up is fj_linux_lockstep (one blocking recvmmsg, one clock
 * read, the period's sendmmsg: three system calls a period). In real time the clock is read once
 * per wake-up and twice around each tick (the stamps of everything in between), and waits are
 * single ppoll/clock_nanosleep calls with absolute or nanosecond timeouts. */
static void run(socket_io_t *io, fj_linux_port_t *p, const fj_linux_options_t *o)
{
    fj_drive_t *d = p->drive;
    uint64_t period_ns = fj_linux_period_ns(d);
    uint64_t now = socket_now_ns(io);
    const uint64_t end = (o->duration_s > 0.0) ? now + (uint64_t)(o->duration_s * 1e9) : UINT64_MAX;
    uint64_t deadline = now + period_ns;
    p->sync_deadline = now + FJ_LINUX_SYNC_SILENCE_NS; /* lockstep: the silence backstop's next expiry */
    p->missed_run = 0U;                                /* lockstep: missed Syncs since the last Sync */
    while (!stop_requested && (now < end)) {
        (void)fj_linux_resync(p, now);               /* with a key, until the host's freshness is set up */
        if (fj_drive_state(d) != FJ_STATE_ENABLED) { /* a ParamRequest may have set control.rate_hz */
            period_ns = fj_linux_period_ns(d);
        }
        if (o->clock == FJ_LINUX_LOCKSTEP) {
            now = fj_linux_lockstep(p, now);
            continue;
        }
        /* Wait until the deadline, waking early for frames in the sensor-synchronous mode. */
        bool sensor_tick = false;
        while (!stop_requested && (now < deadline)) {
            if (o->clock == FJ_LINUX_FREE_RUNNING) {
                socket_sleep_until(io, deadline);
                now = socket_now_ns(io);
            } else {
                const bool ready = socket_wait(io, deadline - now);
                now = socket_now_ns(io);
                if (ready && fj_linux_drain(p, false).sensor) {
                    sensor_tick = true;
                    break;
                }
            }
        }
        if (stop_requested) {
            break;
        }
        bool sensor_rx = sensor_tick;
        if (o->clock == FJ_LINUX_FREE_RUNNING) {
            sensor_rx = fj_linux_drain(p, false).sensor;
        }
        if (!sensor_tick) {
            fj_linux_late(p, o->clock, now, deadline, period_ns);
        } else {
            p->stats.sensor_ticks++;
        }
        const uint64_t woke = now;
        now = fj_linux_tick(p, woke, sensor_rx ? woke : 0U, true);
        /* Next deadline: one period on (free-running), or 1.5 periods after this tick when
         * sensor-synchronous, so that the fallback fires only when a Sensor frame is missing. */
        deadline = fj_linux_next_deadline(o->clock, sensor_tick, deadline, woke, now, period_ns);
    }
}

static void usage(FILE *f, const fj_drive_limits_t *l)
{
    fprintf(f,
            "usage: fj-drive [options]\n"
            "The flexjoint drive on a SocketCAN interface: the firmware's state machine, watchdog,\n"
            "parameter service and control law, exchanging Sensor/VoltageCmd/Heartbeat frames\n"
            "(protocol/README.md). It starts DISABLED with the firmware's default parameters; a host\n"
            "writes parameters with ParamRequest frames while it is not ENABLED (flexjoint hil does)\n"
            "and enables it with StateRequest frames.\n\n"
            "  --can IFACE        CAN interface (default vcan0)\n"
            "  --node N           CAN node id 1..63 (default 1; drive.node is read-only over CAN)\n"
            "  --realtime         (default) run a period on each Sensor frame, with a fallback\n"
            "                     deadline of 1.5 periods so a silent bus still trips the watchdog\n"
            "  --free-running     run periods on absolute deadlines only (clock_nanosleep)\n"
            "  --lockstep         run one period per Sync frame (the emulator owns time)\n"
            "  --sync-timeout-periods N\n"
            "                     lockstep: N missed Syncs in a row while ENABLED latch SYNC_TIMEOUT\n"
            "                     (default %u); a missed Sync is a period of the host's that ended\n"
            "                     without one (its next Sensor frame came first) or, when nothing\n"
            "                     comes at all, each %u ms with neither a Sensor nor a Sync frame\n"
            "  --supply-v V       the power stage's supply: no command above it, whatever\n"
            "                     controller.u_N is written (default %g; at most 24)\n"
            "  --max-sensor-timeout N\n"
            "                     the largest drive.sensor_timeout_periods a write may set (default %u)\n"
            "  --max-rate HZ      the largest control.rate_hz a write may set (default %g)\n"
            "  --duration S       stop after S seconds, at most 86400 (default 0: run until SIGINT/SIGTERM)\n"
            "  --key FILE         the 16-byte key shared with the host (a file of exactly 16 bytes, mode\n"
            "                     0600 or stricter): authenticated CAN FD frames (docs/authentication.md)\n"
            "  --key-fd N         the same key read from the open descriptor N (a pipe or such a file,\n"
            "                     read to its end and closed): a parent hands it over without a file\n"
            "  --insecure         development only, on a private bus: no key, classic CAN frames with\n"
            "                     E2E alone, and ENABLE allowed all the same (Heartbeat.insecure = 1);\n"
            "                     without it a drive with no key refuses ENABLE\n"
            "  --stats FILE       write loop statistics (JSON) at exit; '-' for stdout\n"
            "  --list-params      print every parameter (index, name, range, meaning) and exit\n"
            "  --help             this text\n\n"
            "SIGINT/SIGTERM: 0 V, a final VoltageCmd and Heartbeat, statistics, exit 0.\n"
            "Exit codes: 0 ok, 2 bad arguments (or key file), 3 CAN interface unavailable.\n",
            (unsigned)l->sync_timeout_periods, (unsigned)(FJ_LINUX_SYNC_SILENCE_NS / 1000000U), (double)l->supply_v,
            (unsigned)l->max_sensor_timeout_periods, (double)l->max_rate_hz);
}

static void list_params(void)
{
    for (uint32_t i = 0U; i < fj_drive_param_count(); i++) {
        const fj_param_info_t *p = fj_drive_param_info(i);
        printf("%3" PRIu32 "  %-32s [%g, %g] %s%s%s  %s\n", i, p->name, (double)p->min, (double)p->max, p->unit,
               (p->choices[0] != '\0') ? " choices: " : "", p->choices, p->doc);
    }
}

int main(int argc, char **argv)
{
    fj_linux_options_t o;
    fj_drive_config_t cfg;
    fj_linux_options_default(&o, &cfg);
    switch (fj_linux_parse_args(argc, argv, &o, &cfg, stderr)) {
    case FJ_LINUX_ARGS_HELP:
        usage(stdout, &o.limits);
        return 0;
    case FJ_LINUX_ARGS_LIST:
        list_params();
        return 0;
    case FJ_LINUX_ARGS_BAD:
        return 2;
    case FJ_LINUX_ARGS_RUN:
        break;
    }
    static fj_drive_t drive; /* about 3 KiB: static, not on the stack */
    uint32_t bad = 0U;
    const fj_status_t st = fj_drive_init(&drive, &cfg, &o.limits, &bad);
    if ((st != FJ_OK) && (bad == UINT32_MAX)) {
        fprintf(stderr, "fj-drive: the limits (--supply-v, --max-sensor-timeout, --max-rate) do not hold: %s\n",
                fj_status_str(st));
        return 2;
    }
    if (st != FJ_OK) {
        float v = 0.0F;
        (void)fj_drive_param_get(&cfg, bad, &v);
        fprintf(stderr, "fj-drive: %s = %g: %s\n", fj_drive_param_info(bad)->name, (double)v, fj_status_str(st));
        return 2;
    }
    if ((o.key_path != NULL) || (o.key_fd >= 0)) {
        uint8_t key[FJ_SIPHASH_KEY_BYTES];
        if (read_key(&o, key, stderr) != 0) {
            return 2;
        }
        fj_drive_set_key(&drive, key);
        memset(key, 0, sizeof key);
    } else if (o.insecure) {
        fj_drive_allow_insecure(&drive);
    }
    const int s = open_can(o.iface, fj_drive_node(&drive));
    if (s < 0) {
        return 3;
    }
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    (void)prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
    /* Real time: SCHED_FIFO, so that a woken drive runs at once. Lockstep: SCHED_BATCH, whose woken
     * task does not preempt the one that woke it, so that the drive is not run by the first frame of
     * the emulator's sendmmsg while the period's Sync is still to be queued: one wake-up a period
     * instead of two (the emulator runs SCHED_BATCH in lockstep too; docs/vcan.md). */
    struct sched_param sp;
    memset(&sp, 0, sizeof sp);
    if (o.clock == FJ_LINUX_LOCKSTEP) {
        if (sched_setscheduler(0, SCHED_BATCH, &sp) != 0) {
            fprintf(stderr, "fj-drive: note: SCHED_BATCH not permitted (%s); running at normal priority\n",
                    strerror(errno));
        }
    } else {
        sp.sched_priority = 50;
        if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
            fprintf(stderr, "fj-drive: note: SCHED_FIFO not permitted (%s); running at normal priority\n",
                    strerror(errno));
        }
    }
    fprintf(stderr, "fj-drive: node %u on %s, %g Hz, supply %g V, %s%s\n", (unsigned)fj_drive_node(&drive), o.iface,
            (double)fj_drive_rate_hz(&drive), (double)o.limits.supply_v,
            (o.clock == FJ_LINUX_LOCKSTEP) ? "lockstep"
                                           : ((o.clock == FJ_LINUX_FREE_RUNNING) ? "free-running" : "realtime"),
            ((o.key_path != NULL) || (o.key_fd >= 0))
                ? ", authenticated (key file)"
                : (o.insecure ? ", INSECURE (no key: every node on the bus can command it)"
                              : ", no key: ENABLE refused (--key FILE, or --insecure)"));
    socket_io_t sio = {s, 0U};
    const fj_linux_io_t io = {&sio, socket_recv, socket_wait, socket_send, socket_now_ns, socket_nonce};
    static fj_linux_port_t port; /* its histograms: about 320 KiB */
    fj_linux_port_init(&port, &drive, &io, o.clock == FJ_LINUX_LOCKSTEP);
    run(&sio, &port, &o);
    port.stats.syscalls = sio.syscalls;
    /* Orderly stop: 0 V, a last VoltageCmd and Heartbeat. */
    fj_drive_shutdown(&drive);
    fj_can_frame_t out[FJ_DRIVE_MAX_TX];
    const size_t n = fj_drive_tick(&drive, out, FJ_DRIVE_MAX_TX);
    fj_linux_send(&port, out, n);
    close(s);
    if (o.stats_path != NULL) {
        FILE *f = (strcmp(o.stats_path, "-") == 0) ? stdout : fopen(o.stats_path, "w");
        if (f != NULL) {
            fj_linux_write_stats(f, &port.stats, &drive);
            if (f != stdout) {
                fclose(f);
            }
        }
    }
    return 0;
}
