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
 * - the clock's bookkeeping: the lockstep Sync timer (fj_linux_sync_timer) and the real-time
 *   deadlines (fj_linux_late, fj_linux_next_deadline).
 *
 * The I/O (reading and sending frames, the monotonic clock) comes in through fj_linux_io_t:
 * fj_drive_main.c fills it with recvmmsg, sendmmsg and clock_gettime; a fuzzer with its input.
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

/* Lockstep: the default Sync timeout, in periods of the drive's own timer. Measured (10 s lab runs
 * in a UML guest on a shared 2-core host, protocol/README.md): at most 2 expiries in a row idle,
 * 16 under load (a 31.6 ms gap between Syncs), so the bar of 5 would fault healthy runs
 * there; 100 (0.1 s at 1 kHz, 20 x less than the 2 s before). A real-time host may give 5. */
#define FJ_LINUX_SYNC_TIMEOUT_PERIODS_DEFAULT 100U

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

/* The defaults: vcan0, sensor-synchronous, the board's default limits with the lockstep Sync
 * timeout of FJ_LINUX_SYNC_TIMEOUT_PERIODS_DEFAULT, the firmware's default configuration. */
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
    fj_linux_hist_t latency;  /* sensor frame received -> VoltageCmd sent */
    fj_linux_hist_t compute;  /* tick computation */
    fj_linux_hist_t period;   /* between ticks */
    fj_linux_hist_t lateness; /* wake-up after the deadline (free-running / fallback) */
    uint64_t ticks, deadline_misses, sensor_ticks, fallback_ticks;
    uint64_t frames_rx, frames_tx, tx_errors;
    uint64_t sync_missed;     /* lockstep, ENABLED: timer periods that passed without a Sync */
    uint64_t sync_missed_max; /* the longest run of them */
} fj_linux_stats_t;

/* ---- the port ---- */

#define FJ_LINUX_RX_BATCH 16U /* frames read per call of io.recv */

typedef struct {
    void *ctx;
    /* Up to max pending frames into f[0..], len[i] the bytes read for each (a whole frame is CAN_MTU,
     * classic, or CANFD_MTU, CAN FD), without waiting; returns how many (< 0: none, or an error). */
    int (*recv)(void *ctx, struct canfd_frame *f, unsigned int *len, unsigned int max);
    /* Sends f[0..n-1] in order (a frame with CANFD_FDF in flags as CAN FD, CANFD_MTU bytes; the
     * others as classic, CAN_MTU); returns how many went out (< 0: none). */
    int (*send)(void *ctx, const struct canfd_frame *f, unsigned int n);
    uint64_t (*now_ns)(void *ctx); /* CLOCK_MONOTONIC, ns */
    uint32_t (*nonce)(void *ctx);  /* a resync challenge's nonce: the port's RNG */
} fj_linux_io_t;

/* With a key: the drive challenges the host again this long after its last challenge while it has
 * no freshness of the host's (fj_linux_resync). */
#define FJ_LINUX_RESYNC_NS 100000000ULL

typedef struct {
    fj_linux_io_t io;
    fj_drive_t *drive;
    fj_linux_stats_t stats;
    bool sample_pending;    /* a Sensor frame was accepted since the last tick */
    uint64_t sync_deadline; /* lockstep: the next expiry of the drive's own period timer */
    uint64_t missed_run;    /* lockstep: expiries since the last Sync */
    uint64_t last_tick_ns;  /* the wake-up of the last tick, 0 before the first */
    uint64_t challenged_ns; /* when the drive last challenged the host (0: never) */
} fj_linux_port_t;

typedef struct {
    bool sensor; /* a Sensor frame was accepted, the first since the last tick */
    bool sync;   /* a Sync frame was accepted */
} fj_linux_rx_t;

/* The port on drive d with io; statistics zeroed. */
void fj_linux_port_init(fj_linux_port_t *p, fj_drive_t *d, const fj_linux_io_t *io);

/* Sends frames[0..n-1] (at most FJ_DRIVE_MAX_TX; those beyond count as errors). */
void fj_linux_send(fj_linux_port_t *p, const fj_can_frame_t *frames, size_t n);

/* Hands every pending frame to the drive (batches of FJ_LINUX_RX_BATCH; a read of neither CAN_MTU
 * nor CANFD_MTU is skipped, a classic DLC above 8 keeps 8 data bytes, a CAN FD length above
 * FJ_CAN_DATA_MAX is handed on as FJ_CAN_DATA_MAX + 1 bytes' worth: refused), then sends what
 * fj_drive_poll made due. */
fj_linux_rx_t fj_linux_drain(fj_linux_port_t *p);

/* One control period, woken at t0 (sensor_rx_ns: the stamp of the Sensor frame that woke it, 0 if
 * none): fj_drive_tick, its frames sent, the statistics; report_timing: the wall-clock statistics
 * go to the drive for its Telemetry (not in lockstep). Returns the clock after sending. */
uint64_t fj_linux_tick(fj_linux_port_t *p, uint64_t t0, uint64_t sensor_rx_ns, bool report_timing);

/* With a key, at now: while the drive needs the host's freshness (fj_drive_needs_resync), a
 * DriveResyncRequest every FJ_LINUX_RESYNC_NS (the first at once), sent; returns whether one went. */
bool fj_linux_resync(fj_linux_port_t *p, uint64_t now);

/* The period of the drive's control rate, ns. */
uint64_t fj_linux_period_ns(const fj_drive_t *d);

/* Lockstep, at now with no Sync: if the drive was ENABLED when the wait began (enabled) and its
 * timer expired (now >= sync_deadline), re-arms it one period from now (a stall counts once),
 * counts a missed Sync and, when that latches SYNC_TIMEOUT, sends the Heartbeat; returns whether
 * it expired. */
bool fj_linux_sync_timer(fj_linux_port_t *p, bool enabled, uint64_t now, uint64_t period_ns);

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
