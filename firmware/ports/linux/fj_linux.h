/**
 * fj_linux.h: the logic of fj-drive (the drive on Linux SocketCAN) without its system calls, so
 * that a fuzzer can drive it (tests/fuzz/fuzz_linux_port.c, fuzz_linux_args.c).
 *
 * - the command line: fj_linux_parse_args fills the options and the drive's configuration;
 * - the receive path: fj_linux_drain hands every pending frame (struct canfd_frame, as a socket
 *   with CAN_RAW_FD_FRAMES gives them: a classic frame of CAN_MTU bytes or a CAN FD one of
 *   CANFD_MTU) to fj_drive_receive and sends what fj_drive_poll made due;
 * - authentication: with a key the drive challenges the host (fj_linux_resync) until both agree on
 *   the host's freshness, with a nonce of the port's RNG (getrandom);
 * - a control period: fj_linux_tick runs fj_drive_tick, sends its frames and keeps the loop's
 *   statistics (histograms of 1 us bins, no allocation), and the timing the drive reports;
 * - the lockstep Sync watchdog: in drain, the host's periods without a Sync (a Sensor frame after
 *   another with no Sync between them), and its silence backstop (fj_linux_sync_timer);
 * - a wake-up of the lockstep loop (fj_linux_lockstep): the wait, the frames, the period, the
 *   backstop, in as few system calls as that takes (three a period);
 * - the clock's bookkeeping: the real-time deadlines (fj_linux_late, fj_linux_next_deadline).
 *
 * The I/O (waiting for, reading and sending frames, the monotonic clock) comes in through
 * fj_linux_io_t: fj_drive_main.c fills it with recvmmsg, ppoll, sendmmsg and clock_gettime, one
 * system call each (each counted: fj_linux_stats_t.syscalls); a fuzzer with its input.
 */
#ifndef FJ_LINUX_H
#define FJ_LINUX_H

#include <linux/can.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

#include "fj_drive.h"
#include "fj_drive_config.h"

typedef enum { FJ_LINUX_REALTIME_SYNC, FJ_LINUX_FREE_RUNNING, FJ_LINUX_LOCKSTEP } fj_linux_clock_t;

/* Lockstep: the silence backstop's unit. In lockstep a period is the host's (the emulator owns time),
 * so the drive counts missed Syncs in the host's periods: an accepted Sensor frame after another with
 * no accepted Sync between them is one (that period ended without its Sync), whatever the wall
 * clock did meanwhile. For total silence (no Sensor or Sync frame at all: the host died, and with it
 * the plant's time) the drive's own clock is the backstop: each FJ_LINUX_SYNC_SILENCE_NS without one
 * counts one more missed Sync (re-armed from when it is seen: a stall of the drive counts once).
 * Both feed fj_drive_sync_missed(), so limits.sync_timeout_periods (--sync-timeout-periods, the
 * board's default of 5) is the one limit: 5 host periods without a Sync, or 5 x 20 ms = 0.1 s of
 * silence, latch SYNC_TIMEOUT. The unit against the wall-clock gaps between Syncs measured in a
 * loaded UML guest (protocol/README.md: at most 31.6 ms): a healthy run counts at most one silence
 * before its next Sync, so any limit >= 2 holds there; the floor is a limit of 2 (40 ms). */
#define FJ_LINUX_SYNC_SILENCE_NS 20000000ULL

/* Lockstep: the bound of a read that waits for the host's next frame (io.recv with wait; fj-drive: the
 * socket's SO_RCVTIMEO, set once). The kernel rounds it up to its tick (jiffies: 10 ms at HZ 100, the
 * UML guest's), so it may end anywhere in (0, max(this, a jiffy)]: such a read is made only with at
 * least FJ_LINUX_RECV_WAIT_LEFT_NS left before the silence backstop's expiry, and the last stretch
 * to it is one io.wait with a nanosecond timeout (ppoll), so the backstop expires when it is due. The
 * host's next frame comes long before either in a healthy run (its periods take well under 1 ms). */
#define FJ_LINUX_RECV_WAIT_NS      4000000ULL
#define FJ_LINUX_RECV_WAIT_LEFT_NS 10000000ULL

/* Lockstep while not ENABLED: the wait for frames is 100 ms at most (to see a stop request). */
#define FJ_LINUX_IDLE_WAIT_NS 100000000ULL

/* Lockstep: the ticks whose computation and latency are timed (two clock reads, system calls in a
 * UML guest): one in this many, the first among them, as the emulator samples its round trip every
 * 16th period. The period histogram counts every tick (its stamp is the wake-up's own clock read). */
#define FJ_LINUX_LOCKSTEP_SAMPLE 16U

/* The longest --duration, s (a day: its nanoseconds fit a uint64_t many times over). */
#define FJ_LINUX_MAX_DURATION_S 86400.0

typedef struct {
    const char *iface;
    fj_linux_clock_t clock;
    double duration_s;        /* 0: until SIGINT/SIGTERM; else in (0, FJ_LINUX_MAX_DURATION_S] */
    const char *stats_path;   /* JSON statistics at exit, or NULL */
    fj_drive_limits_t limits; /* the board's: --supply-v, --max-sensor-timeout, --sync-timeout-periods, --max-rate */
    bool insecure;            /* --insecure: no key, ENABLE allowed all the same (development only) */
    const char *key_path;     /* --key FILE: the 16-byte key (authenticated CAN FD frames), or NULL */
    int key_fd;               /* --key-fd N: the key from an inherited descriptor (a pipe), or -1 */
} fj_linux_options_t;

typedef enum {
    FJ_LINUX_ARGS_RUN,  /* options and configuration filled: run the drive */
    FJ_LINUX_ARGS_HELP, /* --help: print the usage and exit 0 */
    FJ_LINUX_ARGS_LIST, /* --list-params: print the parameters and exit 0 */
    FJ_LINUX_ARGS_BAD   /* a bad or incomplete option, said in one line on err: exit 2 */
} fj_linux_args_t;

/* The defaults: vcan0, sensor-synchronous, the board's default limits (fj_drive_limits_default: the
 * lockstep Sync timeout of 5 periods among them), the firmware's default configuration. */
void fj_linux_options_default(fj_linux_options_t *o, fj_drive_config_t *cfg);

/* Reads argv[1..argc-1] into o and cfg (from their defaults, fj_linux_options_default); a bad
 * option is said on err (one line, "fj-drive: ...") and gives FJ_LINUX_ARGS_BAD. Only pointers
 * into argv are kept. */
fj_linux_args_t fj_linux_parse_args(int argc, char *const *argv, fj_linux_options_t *o, fj_drive_config_t *cfg,
                                    FILE *err);

/* ---- statistics ---- */

#define FJ_LINUX_HIST_BINS 20000U /* 0 .. 20 ms */

typedef struct {
    uint32_t bins[FJ_LINUX_HIST_BINS];
    uint64_t count;
    uint32_t max_us;
} fj_linux_hist_t;

void fj_linux_hist_add(fj_linux_hist_t *h, uint64_t ns);
/* The bin (us) of the p-quantile (0..1), 0 for an empty histogram. */
uint32_t fj_linux_hist_percentile(const fj_linux_hist_t *h, double p);

typedef struct {
    fj_linux_hist_t latency;  /* sensor frame received -> VoltageCmd sent (lockstep: sampled ticks) */
    fj_linux_hist_t compute;  /* tick computation (lockstep: one tick in FJ_LINUX_LOCKSTEP_SAMPLE) */
    fj_linux_hist_t period;   /* between ticks (every tick) */
    fj_linux_hist_t lateness; /* wake-up after the deadline (free-running / fallback) */
    uint64_t ticks, deadline_misses, sensor_ticks, fallback_ticks;
    uint64_t frames_rx, frames_tx, tx_errors;
    uint64_t sync_missed;     /* lockstep, ENABLED and armed: missed Syncs (host periods, silences) */
    uint64_t sync_missed_max; /* the longest run of them */
    uint64_t sync_silences;   /* of sync_missed: FJ_LINUX_SYNC_SILENCE_NS without a Sensor or Sync frame */
    uint64_t syscalls;        /* the loop's system calls, as its I/O counts them (fj-drive: every one from its
                                 start to its end, the waits before ENABLE too); "per_tick" in the JSON: / ticks */
    uint64_t wakeups;         /* lockstep: the loop's wake-ups (fj_linux_lockstep calls) */
} fj_linux_stats_t;

/* ---- the port ---- */

#define FJ_LINUX_RX_BATCH 16U /* frames read per call of io.recv */

typedef struct {
    void *ctx;
    /* Up to max pending frames into f[0..], len[i] the bytes read for each (a whole frame is CAN_MTU,
     * classic, or CANFD_MTU, CAN FD); with wait, first waits up to FJ_LINUX_RECV_WAIT_NS (a signal
     * may end that early) for one, then takes those pending with it, else returns at once; returns
     * how many (< 0: none: nothing pending, the wait timed out or was interrupted, or an error). */
    int (*recv)(void *ctx, struct canfd_frame *f, unsigned int *len, unsigned int max, bool wait);
    /* Waits up to timeout_ns (0: not at all) for a frame to read, without reading it (a signal may end
     * the wait early); returns whether one is there. */
    bool (*wait)(void *ctx, uint64_t timeout_ns);
    /* Sends f[0..n-1] in order (a frame with CANFD_FDF in flags as CAN FD, CANFD_MTU bytes; the
     * others as classic, CAN_MTU); returns how many went out (< 0: none). */
    int (*send)(void *ctx, const struct canfd_frame *f, unsigned int n);
    uint64_t (*now_ns)(void *ctx); /* CLOCK_MONOTONIC, ns */
    uint32_t (*nonce)(void *ctx);  /* a resync challenge's nonce: the port's RNG */
} fj_linux_io_t;

typedef struct {
    fj_linux_io_t io;
    fj_drive_t *drive;
    fj_linux_stats_t stats;
    bool lockstep;          /* one period per Sync frame: the Sync watchdog counts the host's periods */
    bool sample_pending;    /* a Sensor frame was accepted since the last tick */
    bool sample_since_sync; /* lockstep: a Sensor frame was accepted since the last Sync */
    bool sync_armed;        /* lockstep: a Sync was accepted while ENABLED, ENABLED since (the drive's
                               Sync watchdog counts from then on: so do the statistics) */
    uint64_t sync_deadline; /* lockstep: the silence backstop's next expiry */
    uint64_t missed_run;    /* lockstep: missed Syncs since the last Sync */
    uint64_t last_tick_ns;  /* the wake-up of the last tick, 0 before the first */
    uint64_t challenged_ns; /* when the drive last challenged the host (0: never) */
    uint32_t challenges;    /* challenges since the drive last had the host's freshness (their waits:
                                fj_drive_resync_wait_ms) */
} fj_linux_port_t;

typedef struct {
    bool sensor; /* a Sensor frame was accepted, the first since the last tick */
    bool sync;   /* a Sync frame was accepted */
    bool period; /* a Sensor or Sync frame was accepted: the host's periods go on (lockstep: the
                    silence backstop re-arms) */
} fj_linux_rx_t;

/* The port on drive d with io, clocked by Sync frames if lockstep; statistics zeroed. */
void fj_linux_port_init(fj_linux_port_t *p, fj_drive_t *d, const fj_linux_io_t *io, bool lockstep);

/* Sends frames[0..n-1] (at most FJ_DRIVE_MAX_TX; those beyond count as errors). */
void fj_linux_send(fj_linux_port_t *p, const fj_can_frame_t *frames, size_t n);

/* Hands every pending frame to the drive (wait: the first read waits for one, io.recv; batches of
 * FJ_LINUX_RX_BATCH, read until a batch is short; a read of neither CAN_MTU
 * nor CANFD_MTU is skipped, a classic DLC above 8 keeps 8 data bytes, a CAN FD length above
 * FJ_CAN_DATA_MAX is handed on as FJ_CAN_DATA_MAX + 1 bytes' worth: refused), then sends what
 * fj_drive_poll made due. In lockstep, frame by frame in their order: an accepted Sensor frame
 * after another with no accepted Sync between them is a host period without its Sync, one
 * fj_drive_sync_missed() (when that latches SYNC_TIMEOUT the Heartbeat goes at the end); an accepted
 * Sync restarts the count. Rejected frames (bad E2E or MAC, a repeated or replayed counter, another
 * node's) count nothing. */
fj_linux_rx_t fj_linux_drain(fj_linux_port_t *p, bool wait);

/* One control period, woken at t0 (sensor_rx_ns: the stamp of the Sensor frame that woke it, 0 if
 * none): fj_drive_tick, its frames sent, the statistics; report_timing: the wall-clock statistics
 * go to the drive for its Telemetry (not in lockstep). The clock is read before the tick and after
 * sending, for the compute and latency histograms: in lockstep only in the sampled ticks (one in
 * FJ_LINUX_LOCKSTEP_SAMPLE). Returns the clock after sending (t0 in a tick not timed). */
uint64_t fj_linux_tick(fj_linux_port_t *p, uint64_t t0, uint64_t sensor_rx_ns, bool report_timing);

/* With a key, at now: while the drive needs the host's freshness (fj_drive_needs_resync), a
 * DriveResyncRequest (the first at once, then after fj_drive_resync_wait_ms: waits doubling from
 * 100 ms up to 1.6 s, the shortest again once answered), sent; returns whether one went. */
bool fj_linux_resync(fj_linux_port_t *p, uint64_t now);

/* The period of the drive's control rate, ns. */
uint64_t fj_linux_period_ns(const fj_drive_t *d);

/* Lockstep, at now with neither a Sensor nor a Sync frame since sync_deadline was armed (the
 * caller re-arms it to FJ_LINUX_SYNC_SILENCE_NS after each): if the drive was ENABLED when the wait
 * began (enabled) and the backstop expired (now >= sync_deadline), re-arms it
 * FJ_LINUX_SYNC_SILENCE_NS from now (a stall counts once), counts a missed Sync (a silence) and,
 * when that latches SYNC_TIMEOUT, sends the Heartbeat; returns whether it expired. */
bool fj_linux_sync_timer(fj_linux_port_t *p, bool enabled, uint64_t now);

/* Lockstep: one wake-up of the loop at now (the clock's last reading); returns the clock's reading
 * after it. While not ENABLED the backstop's deadline is FJ_LINUX_IDLE_WAIT_NS from now (nothing is
 * counted; the wait just ends). The wait: with at least FJ_LINUX_RECV_WAIT_LEFT_NS left before the
 * backstop's expiry, fj_linux_drain waiting (one blocking io.recv, which is also the read), else one
 * io.wait to the expiry itself and, if a frame came, fj_linux_drain. Then one clock read (the
 * wake-up's stamp); a Sync accepted: the period (fj_linux_tick, not reporting timing), stamped
 * by a Sensor frame if one is pending; a Sensor or Sync frame accepted: the backstop re-armed
 * FJ_LINUX_SYNC_SILENCE_NS from the wake-up (or the tick's end, when timed); else
 * fj_linux_sync_timer with whether the drive was ENABLED before the wait. A period of the host's
 * whose frames come together is three system calls: the read, the clock, the VoltageCmd's send
 * (two more clock reads in a timed tick; another read after a full batch). They come together
 * when the drive does not preempt the host's sendmmsg (fj-drive runs SCHED_BATCH in lockstep);
 * a drive that did would wake on a period's Sensor frame alone, then on its Sync: five calls
 * (docs/vcan.md, "fj-drive's system calls"). */
uint64_t fj_linux_lockstep(fj_linux_port_t *p, uint64_t now);

/* A tick that was not woken by a Sensor frame: its lateness after deadline (and the deadlines
 * missed by it), and a fallback tick in the sensor-synchronous mode. */
void fj_linux_late(fj_linux_port_t *p, fj_linux_clock_t clock, uint64_t now, uint64_t deadline, uint64_t period_ns);

/* The deadline after a tick woken at woke that ended at now: one period on (free-running, or a
 * tick without a Sensor frame; re-anchored after an overrun), else 1.5 periods after woke. */
uint64_t fj_linux_next_deadline(fj_linux_clock_t clock, bool sensor_tick, uint64_t deadline, uint64_t woke,
                                uint64_t now, uint64_t period_ns);

/* The statistics as JSON. */
void fj_linux_write_stats(FILE *f, const fj_linux_stats_t *s, const fj_drive_t *d);

#endif /* FJ_LINUX_H */
