/*
 * fj-drive: the flexjoint drive on Linux SocketCAN (the HIL/SIL executable).
 *
 * This file is the Linux port of the drive's HAL: a raw CAN socket with kernel filters for the
 * node's IDs, the monotonic clock, and signals. Everything else (state machine, watchdog,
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
 *   --lockstep           one period per Sync frame: the emulator owns time. The drive's own period
 *                        timer still runs while waiting: each expiry without a Sync is one
 *                        fj_drive_sync_missed(), and --sync-timeout-periods of them in a row while
 *                        ENABLED latch SYNC_TIMEOUT. An expiry re-arms one period from when it was
 *                        seen, so a stalled host (a UML guest stops for tens of ms) counts one.
 *
 * The board's limits (fj_drive_limits_t: the supply, the largest sensor timeout and rate, the Sync
 * timeout) come from the command line, never from the bus.
 */
#define _GNU_SOURCE
#include <errno.h>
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
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "fj_drive.h"
#include "fj_drive_config.h"
#include "fj_params.h"

typedef enum { CLOCK_REALTIME_SYNC, CLOCK_FREE_RUNNING, CLOCK_LOCKSTEP } loop_clock_t;

typedef struct {
    const char *iface;
    loop_clock_t clock;
    double duration_s;        /* 0: until SIGINT/SIGTERM */
    const char *stats_path;   /* JSON statistics at exit, or NULL */
    fj_drive_limits_t limits; /* the board's: --supply-v, --max-sensor-timeout, --sync-timeout-periods, --max-rate */
} options_t;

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

/* ---- statistics: histograms with 1 us bins, no allocation ---- */

#define HIST_BINS 20000U /* 0 .. 20 ms */

typedef struct {
    uint32_t bins[HIST_BINS];
    uint64_t count;
    uint32_t max_us;
} histogram_t;

static void hist_add(histogram_t *h, uint64_t ns)
{
    const uint64_t us = ns / 1000U;
    h->bins[(us < HIST_BINS) ? us : (HIST_BINS - 1U)]++;
    h->count++;
    if (us > h->max_us) {
        h->max_us = (us > UINT32_MAX) ? UINT32_MAX : (uint32_t)us;
    }
}

static uint32_t hist_percentile(const histogram_t *h, double p)
{
    if (h->count == 0U) {
        return 0U;
    }
    const uint64_t rank = (uint64_t)(p * (double)(h->count - 1U));
    uint64_t seen = 0U;
    for (uint32_t i = 0U; i < HIST_BINS; i++) {
        seen += h->bins[i];
        if (seen > rank) {
            return i;
        }
    }
    return HIST_BINS - 1U;
}

typedef struct {
    histogram_t latency;  /* sensor frame received -> VoltageCmd sent */
    histogram_t compute;  /* tick computation */
    histogram_t period;   /* between ticks */
    histogram_t lateness; /* wake-up after the deadline (free-running / fallback) */
    uint64_t ticks, deadline_misses, sensor_ticks, fallback_ticks;
    uint64_t frames_rx, frames_tx, tx_errors;
    uint64_t sync_missed;     /* lockstep, ENABLED: timer periods that passed without a Sync */
    uint64_t sync_missed_max; /* the longest run of them */
} stats_t;

static stats_t stats;

static void print_hist(FILE *f, const char *name, const histogram_t *h, bool last)
{
    fprintf(f,
            "  \"%s\": {\"count\": %" PRIu64 ", \"p50\": %" PRIu32 ", \"p99\": %" PRIu32 ", \"max\": %" PRIu32 "}%s\n",
            name, h->count, hist_percentile(h, 0.5), hist_percentile(h, 0.99), h->max_us, last ? "" : ",");
}

static void write_stats(FILE *f, const fj_drive_t *d)
{
    fprintf(f, "{\n  \"ticks\": %" PRIu64 ", \"sensor_ticks\": %" PRIu64 ", \"fallback_ticks\": %" PRIu64 ",\n",
            stats.ticks, stats.sensor_ticks, stats.fallback_ticks);
    fprintf(f,
            "  \"deadline_misses\": %" PRIu64 ", \"frames_rx\": %" PRIu64 ", \"frames_tx\": %" PRIu64
            ", \"tx_errors\": %" PRIu64 ",\n",
            stats.deadline_misses, stats.frames_rx, stats.frames_tx, stats.tx_errors);
    fprintf(f,
            "  \"frames_rejected\": %" PRIu32 ", \"requests_refused\": %" PRIu32 ", \"state\": %d, \"errors\": %u,\n",
            fj_drive_frames_rejected(d), fj_drive_requests_refused(d), (int)fj_drive_state(d),
            (unsigned)fj_drive_errors(d));
    fprintf(f, "  \"sync_missed\": %" PRIu64 ", \"sync_missed_max\": %" PRIu64 ",\n", stats.sync_missed,
            stats.sync_missed_max);
    fprintf(f, "  \"units\": \"us\",\n");
    print_hist(f, "latency_us", &stats.latency, false);
    print_hist(f, "compute_us", &stats.compute, false);
    print_hist(f, "period_us", &stats.period, false);
    print_hist(f, "lateness_us", &stats.lateness, true);
    fprintf(f, "}\n");
}

/* ---- configuration: the firmware's defaults, the node from --node, the rest over CAN ----
 *
 * As a flashed board, fj-drive starts with fj_drive_config_default(); a host (flexjoint hil, or
 * flexjoint emulate for a board) writes the scenario's parameters with ParamRequest frames while
 * the drive is DISABLED (protocol/README.md). Only the node id, which fixes the CAN IDs and is
 * read-only over CAN, comes from the command line. */

static int set_node(fj_drive_config_t *cfg, const char *text)
{
    char *end = NULL;
    const long node = strtol(text, &end, 10);
    uint32_t index = 0U;
    if (fj_drive_param_find("drive.node", &index) != FJ_OK) {
        return -1;
    }
    const fj_param_info_t *info = fj_drive_param_info(index);
    if ((end == text) || (*end != '\0') || (node < (long)info->min) || (node > (long)info->max) ||
        (fj_drive_param_set(cfg, index, (float)node) != FJ_OK)) {
        fprintf(stderr, "fj-drive: --node %s: must be a whole number in [%g, %g]\n", text, (double)info->min,
                (double)info->max);
        return -1;
    }
    return 0;
}

/* A whole number >= 1 for option opt. */
static int parse_count(const char *opt, const char *text, uint32_t *out)
{
    char *end = NULL;
    const unsigned long n = strtoul(text, &end, 10);
    if ((end == text) || (*end != '\0') || (text[0] == '-') || (n < 1UL) || (n > 1000000UL)) {
        fprintf(stderr, "fj-drive: %s %s: must be a whole number in [1, 1000000]\n", opt, text);
        return -1;
    }
    *out = (uint32_t)n;
    return 0;
}

/* A number in (0, max] for option opt. */
static int parse_positive(const char *opt, const char *text, double max, float *out)
{
    char *end = NULL;
    const double v = strtod(text, &end);
    if ((end == text) || (*end != '\0') || !(v > 0.0) || !(v <= max)) {
        fprintf(stderr, "fj-drive: %s %s: must be a number in (0, %g]\n", opt, text, max);
        return -1;
    }
    *out = (float)v;
    return 0;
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

/* Points msg[i] at the single buffer f[i], for sendmmsg/recvmmsg. */
static void mmsg_init(struct can_frame *f, struct iovec *iov, struct mmsghdr *msg, size_t n)
{
    memset(msg, 0, n * sizeof msg[0]);
    for (size_t i = 0U; i < n; i++) {
        iov[i].iov_base = &f[i];
        iov[i].iov_len = sizeof f[i];
        msg[i].msg_hdr.msg_iov = &iov[i];
        msg[i].msg_hdr.msg_iovlen = 1;
    }
}

/* All frames of one call in one system call (sendmmsg): inside a UML guest each system call
 * costs about 20 us, a sizeable share of a 1 ms period. */
static void send_frames(int s, const fj_can_frame_t *frames, size_t n)
{
    struct can_frame f[FJ_DRIVE_MAX_TX];
    struct iovec iov[FJ_DRIVE_MAX_TX];
    struct mmsghdr msg[FJ_DRIVE_MAX_TX];
    const size_t count = (n < FJ_DRIVE_MAX_TX) ? n : FJ_DRIVE_MAX_TX;
    if (count == 0U) {
        return;
    }
    memset(f, 0, sizeof f);
    mmsg_init(f, iov, msg, count);
    for (size_t i = 0U; i < count; i++) {
        f[i].can_id = frames[i].id;
        f[i].can_dlc = frames[i].dlc;
        memcpy(f[i].data, frames[i].data, 8U);
    }
    const int sent = sendmmsg(s, msg, (unsigned int)count, 0);
    const size_t ok = (sent > 0) ? (size_t)sent : 0U;
    stats.frames_tx += ok;
    stats.tx_errors += n - ok;
}

typedef struct {
    bool sensor;
    bool sync;
} rx_result_t;

/* A Sensor frame was accepted since the last tick (the drive runs the law on it at the next one). */
static bool sample_pending;

#define RX_BATCH 16U

/* Hands every pending frame to the drive (non-blocking, in batches of recvmmsg), then sends what
 * that made due. */
static rx_result_t drain(int s, fj_drive_t *d)
{
    rx_result_t r = {false, false};
    for (;;) {
        struct can_frame f[RX_BATCH];
        struct iovec iov[RX_BATCH];
        struct mmsghdr msg[RX_BATCH];
        mmsg_init(f, iov, msg, RX_BATCH);
        const int got = recvmmsg(s, msg, RX_BATCH, MSG_DONTWAIT, NULL);
        for (int i = 0; i < got; i++) {
            if (msg[i].msg_len != (unsigned int)sizeof f[i]) {
                continue;
            }
            stats.frames_rx++;
            fj_can_frame_t frame;
            frame.id = f[i].can_id;
            frame.dlc = f[i].can_dlc;
            memset(frame.data, 0, sizeof frame.data);
            memcpy(frame.data, f[i].data, (f[i].can_dlc <= 8U) ? f[i].can_dlc : 8U);
            const fj_drive_rx_t rx = fj_drive_receive(d, &frame);
            const bool sample = (rx & FJ_DRIVE_RX_SAMPLE) != 0U;
            r.sensor = r.sensor || (sample && !sample_pending);
            r.sync = r.sync || ((rx & FJ_DRIVE_RX_SYNC) != 0U);
            sample_pending = sample_pending || sample;
        }
        if (got < (int)RX_BATCH) {               /* the queue is empty (or an error): nothing more now */
            fj_can_frame_t out[FJ_DRIVE_MAX_TX]; /* answers due between periods (Heartbeat, ParamResponse) */
            send_frames(s, out, fj_drive_poll(d, out, FJ_DRIVE_MAX_TX));
            return r;
        }
    }
}

/* One control period, woken at t0 (the clock read at wake-up, which also stamps the frames that
 * woke it: sensor_rx_ns, 0 if none). Compute time is fj_drive_tick plus sending; latency runs from
 * the wake-up to the frames sent. Returns the clock after sending. report_timing: send the
 * wall-clock statistics as Telemetry (not in lockstep, where the emulator owns time and the frame
 * log must not depend on the host's speed). */
static uint64_t tick(int s, fj_drive_t *d, uint64_t t0, uint64_t sensor_rx_ns, uint64_t *last_tick_ns,
                     bool report_timing)
{
    const uint64_t tc = now_ns();
    fj_can_frame_t out[FJ_DRIVE_MAX_TX];
    const size_t n = fj_drive_tick(d, out, FJ_DRIVE_MAX_TX);
    sample_pending = false;
    send_frames(s, out, n);
    const uint64_t t1 = now_ns();
    hist_add(&stats.compute, t1 - tc);
    if (sensor_rx_ns != 0U) {
        hist_add(&stats.latency, t1 - sensor_rx_ns);
    }
    if (*last_tick_ns != 0U) {
        hist_add(&stats.period, t0 - *last_tick_ns);
    }
    *last_tick_ns = t0;
    stats.ticks++;
    if (report_timing) {
        fj_drive_timing_t timing;
        timing.period_us =
            (uint16_t)((hist_percentile(&stats.period, 0.5) > 65535U) ? 65535U : hist_percentile(&stats.period, 0.5));
        timing.compute_us = (uint16_t)(((t1 - tc) / 1000U > 65535U) ? 65535U : (t1 - tc) / 1000U);
        timing.latency_us =
            (uint16_t)((sensor_rx_ns != 0U)
                           ? (((t1 - sensor_rx_ns) / 1000U > 65535U) ? 65535U : (t1 - sensor_rx_ns) / 1000U)
                           : 0U);
        timing.jitter_us = (uint16_t)((stats.lateness.max_us > 65535U) ? 65535U : stats.lateness.max_us);
        timing.deadline_misses = (uint32_t)((stats.deadline_misses > UINT32_MAX) ? UINT32_MAX : stats.deadline_misses);
        fj_drive_set_timing(d, &timing);
    }
    return t1;
}

static struct timespec ts_of(uint64_t ns)
{
    struct timespec t;
    t.tv_sec = (time_t)(ns / 1000000000ULL);
    t.tv_nsec = (long)(ns % 1000000000ULL);
    return t;
}

/* The control loop. The clock is read once per wake-up and once after each tick (the stamps of
 * everything in between), and waits are single ppoll/clock_nanosleep calls with absolute or
 * nanosecond timeouts. */
static uint64_t period_ns_of(const fj_drive_t *d) { return (uint64_t)(1.0e9 / (double)fj_drive_rate_hz(d) + 0.5); }

static void run(int s, fj_drive_t *d, const options_t *o)
{
    uint64_t period_ns = period_ns_of(d);
    uint64_t now = now_ns();
    const uint64_t end = (o->duration_s > 0.0) ? now + (uint64_t)(o->duration_s * 1e9) : UINT64_MAX;
    uint64_t last_tick = 0U;
    uint64_t deadline = now + period_ns;
    uint64_t sync_deadline = now + period_ns; /* lockstep: the next expiry of our period timer */
    uint64_t missed_run = 0U;                 /* lockstep: expiries since the last Sync */
    struct pollfd pfd = {s, POLLIN, 0};
    while (!stop_requested && (now < end)) {
        if (fj_drive_state(d) != FJ_STATE_ENABLED) { /* a ParamRequest may have set control.rate_hz */
            period_ns = period_ns_of(d);
        }
        if (o->clock == CLOCK_LOCKSTEP) {
            /* Frames until the next expiry of our own period timer (only while ENABLED: else a
             * tenth of a second, just to see stop_requested). */
            const bool enabled = fj_drive_state(d) == FJ_STATE_ENABLED;
            if (!enabled) {
                sync_deadline = now + 100000000ULL;
            }
            const struct timespec left = ts_of((sync_deadline > now) ? (sync_deadline - now) : 0U);
            const int ready = ppoll(&pfd, 1, &left, NULL);
            now = now_ns();
            if (ready > 0) {
                const rx_result_t r = drain(s, d);
                if (r.sync) { /* the emulator's step: sensors for it came just before */
                    now = tick(s, d, now, (r.sensor || sample_pending) ? now : 0U, &last_tick, false);
                    sync_deadline = now + period_ns;
                    missed_run = 0U;
                    continue;
                }
            }
            if (enabled && (now >= sync_deadline)) { /* a period of ours without a Sync */
                sync_deadline = now + period_ns;     /* re-armed from now: a stall counts once */
                stats.sync_missed++;
                missed_run++;
                stats.sync_missed_max = (missed_run > stats.sync_missed_max) ? missed_run : stats.sync_missed_max;
                if (fj_drive_sync_missed(d)) { /* SYNC_TIMEOUT: its Heartbeat now */
                    fj_can_frame_t out[FJ_DRIVE_MAX_TX];
                    send_frames(s, out, fj_drive_poll(d, out, FJ_DRIVE_MAX_TX));
                }
            }
            continue;
        }
        /* Wait until the deadline, waking early for frames in the sensor-synchronous mode. */
        bool sensor_tick = false;
        while (!stop_requested && (now < deadline)) {
            if (o->clock == CLOCK_FREE_RUNNING) {
                const struct timespec at = ts_of(deadline);
                clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &at, NULL);
                now = now_ns();
            } else {
                const struct timespec left = ts_of(deadline - now);
                const int ready = ppoll(&pfd, 1, &left, NULL);
                now = now_ns();
                if ((ready > 0) && drain(s, d).sensor) {
                    sensor_tick = true;
                    break;
                }
            }
        }
        if (stop_requested) {
            break;
        }
        bool sensor_rx = sensor_tick;
        if (o->clock == CLOCK_FREE_RUNNING) {
            sensor_rx = drain(s, d).sensor;
        }
        if (!sensor_tick) {
            const uint64_t late = (now > deadline) ? (now - deadline) : 0U;
            hist_add(&stats.lateness, late);
            if (late > period_ns) {
                stats.deadline_misses += late / period_ns;
            }
            stats.fallback_ticks += (o->clock == CLOCK_REALTIME_SYNC) ? 1U : 0U;
        } else {
            stats.sensor_ticks++;
        }
        const uint64_t woke = now;
        now = tick(s, d, woke, sensor_rx ? woke : 0U, &last_tick, true);
        /* Next deadline: one period on (free-running), or 1.5 periods after this tick when
         * sensor-synchronous, so that the fallback fires only when a Sensor frame is missing. */
        if (o->clock == CLOCK_FREE_RUNNING || !sensor_tick) {
            deadline += period_ns;
            if (deadline < now) { /* overrun: re-anchor instead of bursting */
                deadline = now + period_ns;
            }
        } else {
            deadline = woke + period_ns + period_ns / 2U;
        }
    }
}

/* Lockstep: the default Sync timeout, in periods of the drive's own timer. Measured (10 s lab runs
 * in a UML guest on a shared 2-core host, protocol/README.md): at most 2 expiries in a row idle,
 * 16 under load (a 31.6 ms gap between Syncs), so the bar of 5 would fault healthy runs
 * there; 100 (0.1 s at 1 kHz, 20 x less than the 2 s before). A real-time host may give 5. */
#define SYNC_TIMEOUT_PERIODS_DEFAULT 100U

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
            "                     lockstep: N periods of the drive's own timer without a Sync\n"
            "                     while ENABLED latch SYNC_TIMEOUT (default %u)\n"
            "  --supply-v V       the power stage's supply: no command above it, whatever\n"
            "                     controller.u_N is written (default %g; at most 24)\n"
            "  --max-sensor-timeout N\n"
            "                     the largest drive.sensor_timeout_periods a write may set (default %u)\n"
            "  --max-rate HZ      the largest control.rate_hz a write may set (default %g)\n"
            "  --duration S       stop after S seconds (default: run until SIGINT/SIGTERM)\n"
            "  --stats FILE       write loop statistics (JSON) at exit; '-' for stdout\n"
            "  --list-params      print every parameter (index, name, range, meaning) and exit\n"
            "  --help             this text\n\n"
            "SIGINT/SIGTERM: 0 V, a final VoltageCmd and Heartbeat, statistics, exit 0.\n"
            "Exit codes: 0 ok, 2 bad arguments, 3 CAN interface unavailable.\n",
            (unsigned)l->sync_timeout_periods, (double)l->supply_v, (unsigned)l->max_sensor_timeout_periods,
            (double)l->max_rate_hz);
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
    options_t o = {"vcan0", CLOCK_REALTIME_SYNC, 0.0, NULL, {0.0F, 0U, 0U, 0.0F}};
    fj_drive_limits_default(&o.limits);
    o.limits.sync_timeout_periods = SYNC_TIMEOUT_PERIODS_DEFAULT;
    fj_drive_config_t cfg;
    fj_drive_config_default(&cfg);
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const bool has_value = (i + 1) < argc;
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            usage(stdout, &o.limits);
            return 0;
        } else if (strcmp(a, "--list-params") == 0) {
            list_params();
            return 0;
        } else if (strcmp(a, "--realtime") == 0) {
            o.clock = CLOCK_REALTIME_SYNC;
        } else if (strcmp(a, "--free-running") == 0) {
            o.clock = CLOCK_FREE_RUNNING;
        } else if (strcmp(a, "--lockstep") == 0) {
            o.clock = CLOCK_LOCKSTEP;
        } else if (strcmp(a, "--can") == 0 && has_value) {
            o.iface = argv[++i];
        } else if (strcmp(a, "--node") == 0 && has_value) {
            if (set_node(&cfg, argv[++i]) != 0) {
                return 2;
            }
        } else if (strcmp(a, "--duration") == 0 && has_value) {
            o.duration_s = strtod(argv[++i], NULL);
        } else if (strcmp(a, "--sync-timeout-periods") == 0 && has_value) {
            if (parse_count(a, argv[++i], &o.limits.sync_timeout_periods) != 0) {
                return 2;
            }
        } else if (strcmp(a, "--max-sensor-timeout") == 0 && has_value) {
            if (parse_count(a, argv[++i], &o.limits.max_sensor_timeout_periods) != 0) {
                return 2;
            }
        } else if (strcmp(a, "--supply-v") == 0 && has_value) {
            if (parse_positive(a, argv[++i], 24.0, &o.limits.supply_v) != 0) {
                return 2;
            }
        } else if (strcmp(a, "--max-rate") == 0 && has_value) {
            if (parse_positive(a, argv[++i], 100000.0, &o.limits.max_rate_hz) != 0) {
                return 2;
            }
        } else if (strcmp(a, "--stats") == 0 && has_value) {
            o.stats_path = argv[++i];
        } else {
            fprintf(stderr, "fj-drive: unknown or incomplete option '%s' (fj-drive --help)\n", a);
            return 2;
        }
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
    struct sched_param sp;
    memset(&sp, 0, sizeof sp);
    sp.sched_priority = 50;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
        fprintf(stderr, "fj-drive: note: SCHED_FIFO not permitted (%s); running at normal priority\n", strerror(errno));
    }
    fprintf(stderr, "fj-drive: node %u on %s, %g Hz, supply %g V, %s\n", (unsigned)fj_drive_node(&drive), o.iface,
            (double)fj_drive_rate_hz(&drive), (double)o.limits.supply_v,
            (o.clock == CLOCK_LOCKSTEP) ? "lockstep" : ((o.clock == CLOCK_FREE_RUNNING) ? "free-running" : "realtime"));
    run(s, &drive, &o);
    /* Orderly stop: 0 V, a last VoltageCmd and Heartbeat. */
    fj_drive_shutdown(&drive);
    fj_can_frame_t out[FJ_DRIVE_MAX_TX];
    const size_t n = fj_drive_tick(&drive, out, FJ_DRIVE_MAX_TX);
    send_frames(s, out, n);
    close(s);
    if (o.stats_path != NULL) {
        FILE *f = (strcmp(o.stats_path, "-") == 0) ? stdout : fopen(o.stats_path, "w");
        if (f != NULL) {
            write_stats(f, &drive);
            if (f != stdout) {
                fclose(f);
            }
        }
    }
    return 0;
}
