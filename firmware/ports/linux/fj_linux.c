/* fj_linux.c: the logic of fj-drive without its system calls (fj_linux.h). */
#include "fj_linux.h"

#include <inttypes.h>
#include <stdlib.h>
#include <string.h>

#include "fj_params.h"

/* ---- the command line ----
 *
 * As a flashed board, fj-drive starts with fj_drive_config_default(); a host (flexjoint hil, or
 * flexjoint emulate for a board) writes the scenario's parameters with ParamRequest frames while
 * the drive is DISABLED (protocol/README.md). Only the node id, which fixes the CAN IDs and is
 * read-only over CAN, comes from the command line. */

void fj_linux_options_default(fj_linux_options_t *o, fj_drive_config_t *cfg)
{
    memset(o, 0, sizeof *o);
    o->iface = "vcan0";
    o->clock = FJ_LINUX_REALTIME_SYNC;
    o->duration_s = 0.0;
    o->stats_path = NULL;
    o->key_fd = -1;
    fj_drive_limits_default(&o->limits);
    fj_drive_config_default(cfg);
}

static int set_node(fj_drive_config_t *cfg, const char *text, FILE *err)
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
        (void)fprintf(err, "fj-drive: --node %s: must be a whole number in [%g, %g]\n", text, (double)info->min,
                      (double)info->max);
        return -1;
    }
    return 0;
}

/* A whole number >= 1 for option opt. */
static int parse_count(const char *opt, const char *text, uint32_t *out, FILE *err)
{
    char *end = NULL;
    const unsigned long n = strtoul(text, &end, 10);
    if ((end == text) || (*end != '\0') || (text[0] == '-') || (n < 1UL) || (n > 1000000UL)) {
        (void)fprintf(err, "fj-drive: %s %s: must be a whole number in [1, 1000000]\n", opt, text);
        return -1;
    }
    *out = (uint32_t)n;
    return 0;
}

/* --key-fd N: an inherited descriptor, 3 or above (0 to 2 are the standard streams). */
static int parse_key_fd(const char *text, int *out, FILE *err)
{
    char *end = NULL;
    const long n = strtol(text, &end, 10);
    if ((end == text) || (*end != '\0') || (n < 3L) || (n > 65535L)) {
        (void)fprintf(err, "fj-drive: --key-fd %s: must be an open descriptor in [3, 65535]\n", text);
        return -1;
    }
    *out = (int)n;
    return 0;
}

/* A number in (0, max] for option opt. */
static int parse_positive(const char *opt, const char *text, double max, double *out, FILE *err)
{
    char *end = NULL;
    const double v = strtod(text, &end);
    if ((end == text) || (*end != '\0') || !(v > 0.0) || !(v <= max)) {
        (void)fprintf(err, "fj-drive: %s %s: must be a number in (0, %g]\n", opt, text, max);
        return -1;
    }
    *out = v;
    return 0;
}

/* --duration: 0 (until a signal) or a number of seconds up to FJ_LINUX_MAX_DURATION_S. */
static int parse_duration(const char *text, double *out, FILE *err)
{
    char *end = NULL;
    const double v = strtod(text, &end);
    if ((end == text) || (*end != '\0') || !(v >= 0.0) || !(v <= FJ_LINUX_MAX_DURATION_S)) {
        (void)fprintf(err,
                      "fj-drive: --duration %s: must be a number of seconds in [0, %g] (0: until SIGINT/SIGTERM)\n",
                      text, FJ_LINUX_MAX_DURATION_S);
        return -1;
    }
    *out = v;
    return 0;
}

static int parse_positive_float(const char *opt, const char *text, double max, float *out, FILE *err)
{
    double v = 0.0;
    if (parse_positive(opt, text, max, &v, err) != 0) {
        return -1;
    }
    *out = (float)v;
    return 0;
}

fj_linux_args_t fj_linux_parse_args(int argc, char *const *argv, fj_linux_options_t *o, fj_drive_config_t *cfg,
                                    FILE *err)
{
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const bool has_value = (i + 1) < argc;
        int bad = 0;
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            return FJ_LINUX_ARGS_HELP;
        } else if (strcmp(a, "--list-params") == 0) {
            return FJ_LINUX_ARGS_LIST;
        } else if (strcmp(a, "--realtime") == 0) {
            o->clock = FJ_LINUX_REALTIME_SYNC;
        } else if (strcmp(a, "--free-running") == 0) {
            o->clock = FJ_LINUX_FREE_RUNNING;
        } else if (strcmp(a, "--insecure") == 0) {
            o->insecure = true;
        } else if (strcmp(a, "--key") == 0 && has_value) {
            o->key_path = argv[++i];
        } else if (strcmp(a, "--key-fd") == 0 && has_value) {
            bad = parse_key_fd(argv[++i], &o->key_fd, err);
        } else if (strcmp(a, "--lockstep") == 0) {
            o->clock = FJ_LINUX_LOCKSTEP;
        } else if (strcmp(a, "--can") == 0 && has_value) {
            o->iface = argv[++i];
        } else if (strcmp(a, "--node") == 0 && has_value) {
            bad = set_node(cfg, argv[++i], err);
        } else if (strcmp(a, "--duration") == 0 && has_value) {
            bad = parse_duration(argv[++i], &o->duration_s, err);
        } else if (strcmp(a, "--sync-timeout-periods") == 0 && has_value) {
            bad = parse_count(a, argv[++i], &o->limits.sync_timeout_periods, err);
        } else if (strcmp(a, "--max-sensor-timeout") == 0 && has_value) {
            bad = parse_count(a, argv[++i], &o->limits.max_sensor_timeout_periods, err);
        } else if (strcmp(a, "--supply-v") == 0 && has_value) {
            bad = parse_positive_float(a, argv[++i], 24.0, &o->limits.supply_v, err);
        } else if (strcmp(a, "--max-rate") == 0 && has_value) {
            bad = parse_positive_float(a, argv[++i], 100000.0, &o->limits.max_rate_hz, err);
        } else if (strcmp(a, "--stats") == 0 && has_value) {
            o->stats_path = argv[++i];
        } else {
            (void)fprintf(err, "fj-drive: unknown or incomplete option '%s' (fj-drive --help)\n", a);
            return FJ_LINUX_ARGS_BAD;
        }
        if (bad != 0) {
            return FJ_LINUX_ARGS_BAD;
        }
    }
    const bool keyed = (o->key_path != NULL) || (o->key_fd >= 0);
    if (o->insecure && keyed) {
        (void)fprintf(err,
                      "fj-drive: --insecure and --key exclude each other (a drive with a key is never insecure)\n");
        return FJ_LINUX_ARGS_BAD;
    }
    if ((o->key_path != NULL) && (o->key_fd >= 0)) {
        (void)fprintf(err, "fj-drive: --key and --key-fd exclude each other (one key)\n");
        return FJ_LINUX_ARGS_BAD;
    }
    return FJ_LINUX_ARGS_RUN;
}

/* ---- statistics ---- */

void fj_linux_hist_add(fj_linux_hist_t *h, uint64_t ns)
{
    const uint64_t us = ns / 1000U;
    h->bins[(us < FJ_LINUX_HIST_BINS) ? us : (FJ_LINUX_HIST_BINS - 1U)]++;
    h->count++;
    if (us > h->max_us) {
        h->max_us = (us > UINT32_MAX) ? UINT32_MAX : (uint32_t)us;
    }
}

uint32_t fj_linux_hist_percentile(const fj_linux_hist_t *h, double p)
{
    if (h->count == 0U) {
        return 0U;
    }
    const uint64_t rank = (uint64_t)(p * (double)(h->count - 1U));
    uint64_t seen = 0U;
    for (uint32_t i = 0U; i < FJ_LINUX_HIST_BINS; i++) {
        seen += h->bins[i];
        if (seen > rank) {
            return i;
        }
    }
    return FJ_LINUX_HIST_BINS - 1U;
}

static void print_hist(FILE *f, const char *name, const fj_linux_hist_t *h, bool last)
{
    (void)fprintf(
        f, "  \"%s\": {\"count\": %" PRIu64 ", \"p50\": %" PRIu32 ", \"p99\": %" PRIu32 ", \"max\": %" PRIu32 "}%s\n",
        name, h->count, fj_linux_hist_percentile(h, 0.5), fj_linux_hist_percentile(h, 0.99), h->max_us,
        last ? "" : ",");
}

void fj_linux_write_stats(FILE *f, const fj_linux_stats_t *s, const fj_drive_t *d)
{
    (void)fprintf(f, "{\n  \"ticks\": %" PRIu64 ", \"sensor_ticks\": %" PRIu64 ", \"fallback_ticks\": %" PRIu64 ",\n",
                  s->ticks, s->sensor_ticks, s->fallback_ticks);
    (void)fprintf(f,
                  "  \"deadline_misses\": %" PRIu64 ", \"frames_rx\": %" PRIu64 ", \"frames_tx\": %" PRIu64
                  ", \"tx_errors\": %" PRIu64 ",\n",
                  s->deadline_misses, s->frames_rx, s->frames_tx, s->tx_errors);
    (void)fprintf(
        f, "  \"frames_rejected\": %" PRIu32 ", \"requests_refused\": %" PRIu32 ", \"state\": %d, \"errors\": %u,\n",
        fj_drive_frames_rejected(d), fj_drive_requests_refused(d), (int)fj_drive_state(d),
        (unsigned)fj_drive_errors(d));
    (void)fprintf(f,
                  "  \"sync_missed\": %" PRIu64 ", \"sync_missed_max\": %" PRIu64 ", \"sync_silences\": %" PRIu64 ",\n",
                  s->sync_missed, s->sync_missed_max, s->sync_silences);
    (void)fprintf(f, "  \"syscalls\": {\"total\": %" PRIu64 ", \"per_tick\": %.3f}, \"wakeups\": %" PRIu64 ",\n",
                  s->syscalls, (s->ticks > 0U) ? (double)s->syscalls / (double)s->ticks : 0.0, s->wakeups);
    (void)fprintf(f,
                  "  \"auth\": {\"ok\": %" PRIu32 ", \"bad_mac\": %" PRIu32 ", \"stale\": %" PRIu32
                  ", \"not_synced\": %" PRIu32 ", \"bad_length\": %" PRIu32 ", \"bad_challenge\": %" PRIu32 "},\n",
                  fj_drive_auth_count(d, FJ_SECOC_OK), fj_drive_auth_count(d, FJ_SECOC_BAD_MAC),
                  fj_drive_auth_count(d, FJ_SECOC_STALE), fj_drive_auth_count(d, FJ_SECOC_NOT_SYNCED),
                  fj_drive_auth_count(d, FJ_SECOC_BAD_LENGTH), fj_drive_auth_count(d, FJ_SECOC_BAD_CHALLENGE));
    (void)fprintf(f, "  \"units\": \"us\",\n");
    print_hist(f, "latency_us", &s->latency, false);
    print_hist(f, "compute_us", &s->compute, false);
    print_hist(f, "period_us", &s->period, false);
    print_hist(f, "lateness_us", &s->lateness, true);
    (void)fprintf(f, "}\n");
}

/* ---- the port ---- */

void fj_linux_port_init(fj_linux_port_t *p, fj_drive_t *d, const fj_linux_io_t *io, bool lockstep)
{
    memset(p, 0, sizeof *p);
    p->io = *io;
    p->drive = d;
    p->lockstep = lockstep;
}

void fj_linux_send(fj_linux_port_t *p, const fj_can_frame_t *frames, size_t n)
{
    struct canfd_frame f[FJ_DRIVE_MAX_TX];
    const size_t count = (n < FJ_DRIVE_MAX_TX) ? n : FJ_DRIVE_MAX_TX;
    if (count == 0U) {
        return;
    }
    memset(f, 0, sizeof f);
    for (size_t i = 0U; i < count; i++) {
        const uint8_t len = (frames[i].dlc <= FJ_CAN_DATA_MAX) ? frames[i].dlc : (uint8_t)FJ_CAN_DATA_MAX;
        f[i].can_id = frames[i].id;
        f[i].len = len;
        f[i].flags = (len > 8U) ? (uint8_t)(CANFD_FDF | CANFD_BRS) : 0U; /* a secured frame: CAN FD with BRS */
        memcpy(f[i].data, frames[i].data, len);
    }
    const int sent = p->io.send(p->io.ctx, f, (unsigned int)count);
    const size_t ok = (sent > 0) ? (size_t)sent : 0U;
    p->stats.frames_tx += ok;
    p->stats.tx_errors += n - ok;
}

/* Lockstep: one missed Sync (in the statistics when the drive counts it: ENABLED, armed); true when the
 * drive is in FAULT after it. */
static bool sync_missed(fj_linux_port_t *p)
{
    if (p->sync_armed && (fj_drive_state(p->drive) == FJ_STATE_ENABLED)) {
        fj_linux_stats_t *s = &p->stats;
        s->sync_missed++;
        p->missed_run++;
        s->sync_missed_max = (p->missed_run > s->sync_missed_max) ? p->missed_run : s->sync_missed_max;
    }
    return fj_drive_sync_missed(p->drive);
}

/* Lockstep, one accepted frame (rx): a Sync ends the host's period (and arms the watchdog while
 * ENABLED, as the drive's own); a Sensor frame with one before it since the last Sync starts a period
 * whose predecessor had no Sync. */
static void lockstep_rx(fj_linux_port_t *p, fj_drive_rx_t rx)
{
    const bool enabled = fj_drive_state(p->drive) == FJ_STATE_ENABLED;
    p->sync_armed = p->sync_armed && enabled; /* leaving ENABLED disarms it (as ENABLE does the drive's) */
    if ((rx & FJ_DRIVE_RX_SYNC) != 0U) {
        p->sync_armed = enabled;
        p->sample_since_sync = false;
        p->missed_run = 0U;
    } else if ((rx & FJ_DRIVE_RX_SAMPLE) != 0U) {
        if (p->sample_since_sync) {
            (void)sync_missed(p); /* a SYNC_TIMEOUT's Heartbeat: with the answers at the end of drain */
        }
        p->sample_since_sync = true;
    }
}

fj_linux_rx_t fj_linux_drain(fj_linux_port_t *p, bool wait)
{
    fj_linux_rx_t r = {false, false, false};
    for (bool first = true;; first = false) {
        struct canfd_frame f[FJ_LINUX_RX_BATCH];
        unsigned int len[FJ_LINUX_RX_BATCH];
        const int got = p->io.recv(p->io.ctx, f, len, FJ_LINUX_RX_BATCH, wait && first);
        for (int i = 0; i < got; i++) {
            const bool fd = len[i] == (unsigned int)CANFD_MTU;
            if (!fd && (len[i] != (unsigned int)CAN_MTU)) {
                continue;
            }
            p->stats.frames_rx++;
            fj_can_frame_t frame;
            frame.id = f[i].can_id;
            memset(frame.data, 0, sizeof frame.data);
            if (fd) { /* a length the protocol never uses is kept beyond FJ_CAN_DATA_MAX: refused */
                frame.dlc = (f[i].len <= FJ_CAN_DATA_MAX) ? f[i].len : (uint8_t)(FJ_CAN_DATA_MAX + 1U);
                memcpy(frame.data, f[i].data, (f[i].len <= FJ_CAN_DATA_MAX) ? f[i].len : FJ_CAN_DATA_MAX);
            } else {
                frame.dlc = (f[i].len <= 8U) ? f[i].len : 9U; /* can_dlc 9..15: 8 bytes, a length never valid */
                memcpy(frame.data, f[i].data, (f[i].len <= 8U) ? f[i].len : 8U);
            }
            const fj_drive_rx_t rx = fj_drive_receive(p->drive, &frame);
            if (FJ_DRIVE_RX_CMD(rx) == FJ_PROTO_CMD_HOST_RESYNC_REQUEST) {
                p->challenged_ns = 0U; /* a host starting a session: challenge it back at once */
            }
            const bool sample = (rx & FJ_DRIVE_RX_SAMPLE) != 0U;
            const bool sync = (rx & FJ_DRIVE_RX_SYNC) != 0U;
            if (p->lockstep) {
                lockstep_rx(p, rx);
            }
            r.sensor = r.sensor || (sample && !p->sample_pending);
            r.sync = r.sync || sync;
            r.period = r.period || sample || sync;
            p->sample_pending = p->sample_pending || sample;
        }
        if (got < (int)FJ_LINUX_RX_BATCH) {      /* the queue is empty (or an error): nothing more now */
            fj_can_frame_t out[FJ_DRIVE_MAX_TX]; /* answers due between periods (Heartbeat, ParamResponse) */
            fj_linux_send(p, out, fj_drive_poll(p->drive, out, FJ_DRIVE_MAX_TX));
            return r;
        }
    }
}

static uint16_t us16(uint64_t us) { return (uint16_t)((us > 65535U) ? 65535U : us); }

uint64_t fj_linux_tick(fj_linux_port_t *p, uint64_t t0, uint64_t sensor_rx_ns, bool report_timing)
{
    fj_linux_stats_t *s = &p->stats;
    const bool timed = !p->lockstep || ((s->ticks % FJ_LINUX_LOCKSTEP_SAMPLE) == 0U);
    const uint64_t tc = timed ? p->io.now_ns(p->io.ctx) : t0;
    fj_can_frame_t out[FJ_DRIVE_MAX_TX];
    const size_t n = fj_drive_tick(p->drive, out, FJ_DRIVE_MAX_TX);
    p->sample_pending = false;
    fj_linux_send(p, out, n);
    const uint64_t t1 = timed ? p->io.now_ns(p->io.ctx) : t0;
    if (timed) {
        fj_linux_hist_add(&s->compute, t1 - tc);
        if (sensor_rx_ns != 0U) {
            fj_linux_hist_add(&s->latency, t1 - sensor_rx_ns);
        }
    }
    if (p->last_tick_ns != 0U) {
        fj_linux_hist_add(&s->period, t0 - p->last_tick_ns);
    }
    p->last_tick_ns = t0;
    s->ticks++;
    if (report_timing) {
        fj_drive_timing_t timing;
        timing.period_us = us16(fj_linux_hist_percentile(&s->period, 0.5));
        timing.compute_us = us16((t1 - tc) / 1000U);
        timing.latency_us = (sensor_rx_ns != 0U) ? us16((t1 - sensor_rx_ns) / 1000U) : 0U;
        timing.jitter_us = us16(s->lateness.max_us);
        timing.deadline_misses = (uint32_t)((s->deadline_misses > UINT32_MAX) ? UINT32_MAX : s->deadline_misses);
        fj_drive_set_timing(p->drive, &timing);
    }
    return t1;
}

bool fj_linux_resync(fj_linux_port_t *p, uint64_t now)
{
    if (!fj_drive_needs_resync(p->drive)) {
        p->challenges = 0U; /* answered (or no key): the next one waits the shortest again */
        return false;
    }
    if ((p->challenged_ns != 0U) && (p->challenges > 0U) &&
        ((now - p->challenged_ns) < (1000000ULL * fj_drive_resync_wait_ms(p->challenges - 1U)))) {
        return false;
    }
    p->challenges += (p->challenges < UINT32_MAX) ? 1U : 0U;
    p->challenged_ns = (now != 0U) ? now : 1U;
    fj_drive_challenge(p->drive, p->io.nonce(p->io.ctx));
    fj_can_frame_t out[FJ_DRIVE_MAX_TX];
    fj_linux_send(p, out, fj_drive_poll(p->drive, out, FJ_DRIVE_MAX_TX));
    return true;
}

uint64_t fj_linux_period_ns(const fj_drive_t *d) { return (uint64_t)(1.0e9 / (double)fj_drive_rate_hz(d) + 0.5); }

bool fj_linux_sync_timer(fj_linux_port_t *p, bool enabled, uint64_t now)
{
    if (!enabled || (now < p->sync_deadline)) {
        return false;
    }
    p->sync_deadline = now + FJ_LINUX_SYNC_SILENCE_NS; /* re-armed from now: a stall counts once */
    p->stats.sync_silences += (p->sync_armed && (fj_drive_state(p->drive) == FJ_STATE_ENABLED)) ? 1U : 0U;
    if (sync_missed(p)) { /* SYNC_TIMEOUT: its Heartbeat now */
        fj_can_frame_t out[FJ_DRIVE_MAX_TX];
        fj_linux_send(p, out, fj_drive_poll(p->drive, out, FJ_DRIVE_MAX_TX));
    }
    return true;
}

uint64_t fj_linux_lockstep(fj_linux_port_t *p, uint64_t now)
{
    const bool enabled = fj_drive_state(p->drive) == FJ_STATE_ENABLED;
    if (!enabled) {
        p->sync_deadline = now + FJ_LINUX_IDLE_WAIT_NS;
    }
    p->stats.wakeups++;
    const uint64_t left = (p->sync_deadline > now) ? (p->sync_deadline - now) : 0U;
    fj_linux_rx_t r = {false, false, false};
    if (left >= FJ_LINUX_RECV_WAIT_LEFT_NS) {
        r = fj_linux_drain(p, true);          /* the wait is the read: one system call */
    } else if (p->io.wait(p->io.ctx, left)) { /* the backstop's last stretch, to its expiry exactly */
        r = fj_linux_drain(p, false);
    }
    uint64_t t = p->io.now_ns(p->io.ctx);
    if (r.sync) { /* the emulator's step: sensors for it came just before */
        t = fj_linux_tick(p, t, (r.sensor || p->sample_pending) ? t : 0U, false);
    }
    if (r.period) { /* the host's periods go on: no silence */
        p->sync_deadline = t + FJ_LINUX_SYNC_SILENCE_NS;
    } else {
        (void)fj_linux_sync_timer(p, enabled, t); /* FJ_LINUX_SYNC_SILENCE_NS of silence */
    }
    return t;
}

void fj_linux_late(fj_linux_port_t *p, fj_linux_clock_t clock, uint64_t now, uint64_t deadline, uint64_t period_ns)
{
    const uint64_t late = (now > deadline) ? (now - deadline) : 0U;
    fj_linux_hist_add(&p->stats.lateness, late);
    if (late > period_ns) {
        p->stats.deadline_misses += late / period_ns;
    }
    p->stats.fallback_ticks += (clock == FJ_LINUX_REALTIME_SYNC) ? 1U : 0U;
}

uint64_t fj_linux_next_deadline(fj_linux_clock_t clock, bool sensor_tick, uint64_t deadline, uint64_t woke,
                                uint64_t now, uint64_t period_ns)
{
    if (clock == FJ_LINUX_FREE_RUNNING || !sensor_tick) {
        const uint64_t next = deadline + period_ns;
        return (next < now) ? now + period_ns : next; /* overrun: re-anchor instead of bursting */
    }
    return woke + period_ns + period_ns / 2U;
}
