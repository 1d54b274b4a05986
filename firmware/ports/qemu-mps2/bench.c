/*
 * bench.c: the controller benchmark, one program for the host and for Cortex-M4F under QEMU.
 *
 * It configures one drive with the `lab` scenario's settings (emulator/flexjoint/scenarios/lab.toml
 * and its overlays: the robust law with the observer, 1 kHz, 4096-count encoders, 12-bit ADC)
 * and runs fj_loop_step() on a synthetic sensor sequence made with integer arithmetic only, so
 * that both machines feed the core the very same bits. It prints, one "key value" per line:
 *
 *   config_hash   FNV-1a of every parameter (fj_param_get, float32 bits, index order): equals the
 *                 hash of the lab scenario's configuration (tests/python/test_bench.py checks)
 *   u_hash        FNV-1a of the float32 bits of u, every step
 *   signals_hash  FNV-1a of every fj_signals.h signal, every step
 *   sig NAME BITS every signal after the last step
 *   stack_bytes   Cortex-M only: the deepest stack use of the steps (below the loop's own frame)
 *
 * and exits 0 only if every step returned FJ_OK. Each fj_loop_step() call is bracketed by calls of
 * fj_bench_mark(), where the instruction-counting QEMU plugin (tools/qemu-insn-count) opens and
 * closes a counting window; one empty window (two marks in a row) comes first and measures what
 * the bracketing itself costs. `flexjoint bench` (emulator/flexjoint/host/bench.py) runs all of it.
 *
 * Arguments are "key=value" words; other words are skipped, since picolibc's semihosting start-up
 * passes "program-name" first, then QEMU's arg= words (`flexjoint bench` makes fj_bench the first):
 *   steps=N    steps per run (default 5000, 5 s of the lab run)
 *   repeat=R   timed runs before the reported one, each from fj_loop_init (default 5)
 *   time=1     print host_ns_per_step, the best run's processor time per step (clock()); the
 *              timed runs skip the signal hashing, so they time the step, the input generator
 *              (about 20 integer operations) and the u hash only
 *   trace=1    print "trace K U" after every step, u's float32 bits in hex; trace=2 adds every
 *              signal (how `flexjoint bench` finds where and by how much two machines differ)
 *   mac=N      instead of the steps, the cost of authenticating N frames (docs/authentication.md):
 *              windows, in this order, of the empty bracket; fj_secoc_rx_init (the SipHash key);
 *              bench_cmac_init (AES key expansion and CMAC subkeys); then N each of SipHash-2-4
 *              over 14 bytes (CAN ID 2 + payload 8 + freshness 4), fj_secoc_protect and
 *              fj_secoc_verify of an 8-byte payload (the whole per-frame work, trailer included),
 *              AES-CMAC over the same 14 bytes (bench_aes_cmac.c, the comparison) and
 *              fj_siphash24_words over them as two words (what fj_secoc_mac calls); it prints
 *              mac_frames, the FNV-1a hashes of the SipHash values and of the CMAC tags (equal on
 *              both machines), how many frames verified OK (N) and siphash_words_differ, the
 *              messages whose two-word SipHash differs from fj_siphash24's (0)
 *   tick=N     instead of the steps, N enabled periods of the whole drive (fj_drive.h) as a port
 *              runs them in real time: each window carries the frames the emulator sends at the
 *              start of a period (period_frames of emulator/flexjoint/plant/timing.py), in its
 *              order: a Sensor frame, and in every BENCH_AUX_DIVIDER-th period (the first window
 *              included) a SensorAux with the bus voltage, each through fj_drive_receive()
 *              (E2E-checked, unwrapped), then fj_drive_tick() (the loop step, the watchdogs, the
 *              Heartbeat and Telemetry frames when due, the VoltageCmd, all E2E-protected), after the
 *              empty window; the Sensor frames come from the same synthetic sensor sequence, every
 *              frame encoded outside the windows; it prints tick_periods, tick_frames_in,
 *              tick_frames_out and tick_enabled (1 if the drive was still ENABLED after the last
 *              period). A drive without a key (fj_drive_allow_insecure): E2E only, classic frames
 *   tick_auth=N the same with a key (docs/authentication.md): after the resync (outside the windows)
 *              every frame of a window is a secured CAN FD frame that fj_drive_receive verifies
 *              (fj_secoc_verify) and the VoltageCmd and Heartbeat are secured (fj_secoc_protect); it
 *              also prints tick_auth 1 and tick_bad_mac (0: every frame verified)
 *   bus_mv=M   the bus voltage the SensorAux frames carry, mV: the scenario's actuator.supply_v as
 *              the emulator sends it (`flexjoint bench` passes lab's); tick and tick_auth need it
 *   lockstep=1 with tick or tick_auth: each window also carries the Sync the emulator sends last in
 *              a lockstep period (the step k, its time), on which a lockstep port ticks
 *   design=1   instead of the steps, what enabling the drive costs in the core (its observer's
 *              design above all): windows, in this order, of the empty bracket, fj_config_check()
 *              (the drive's check of the whole set, which designs the observer into a scratch)
 *              and fj_loop_init() (which designs the loop's own); it prints both statuses and
 *              design_iterations, the iterations of the observer's gain (fj_observer_t.iterations)
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "bench_aes_cmac.h"
#include "fj_drive.h"
#include "fj_drive_config.h"
#include "fj_loop.h"
#include "fj_params.h"
#include "fj_secoc.h"
#include "fj_signals.h"
#include "fj_siphash.h"

#define BENCH_DEFAULT_STEPS 5000UL
#define BENCH_MAX_SIGNALS   64U
#define BENCH_BUS_MV_MAX    60000UL /* the SensorAux bus_voltage range, 0 .. 60 V */
#define FNV_OFFSET          2166136261UL
#define FNV_PRIME           16777619UL

/* The lab scenario's drive settings (emulator/flexjoint/scenarios/lab.toml with its overlays),
 * generated at build time by tools/lab_settings.py (cmake/fj_settings.cmake); `flexjoint bench`
 * checks that this configuration hashes like lab.toml's. */
extern const fj_drive_setting_t fj_lab_settings[];
extern const uint32_t fj_lab_settings_count;

/* The counting plugin watches this function's first instruction; it must stay a real call. */
void fj_bench_mark(void);
__attribute__((noinline)) void fj_bench_mark(void) { __asm__ volatile("" ::: "memory"); }

static uint32_t fnv_word(uint32_t h, uint32_t w) { return (uint32_t)((h ^ w) * FNV_PRIME); }

static uint32_t float_bits(float f)
{
    uint32_t w;
    memcpy(&w, &f, sizeof w);
    return w;
}

static uint32_t config_hash(const fj_drive_config_t *cfg)
{
    uint32_t h = (uint32_t)FNV_OFFSET;
    for (uint32_t i = 0U; i < fj_drive_param_count(); i++) {
        float value = 0.0F;
        (void)fj_drive_param_get(cfg, i, &value);
        h = fnv_word(h, float_bits(value));
    }
    return h;
}

static int configure(fj_drive_config_t *cfg)
{
    fj_drive_config_default(cfg);
    uint32_t bad = 0U;
    if (fj_drive_config_apply(cfg, fj_lab_settings, fj_lab_settings_count, &bad) != FJ_OK) {
        printf("error bad setting %s\n", fj_lab_settings[bad].name);
        return 1;
    }
    return 0;
}

/*
 * The synthetic sensor sequence: the link swings like the reference sin(t - 1) with 640 counts
 * (0.98 rad) amplitude from a Minsky integer oscillator (Q16 counts, about 1.007 rad/s); the motor
 * follows N = 70 times the link plus a twist; the current code moves around mid-scale with the
 * swing. A xorshift32 adds count jitter to the motor encoder and the ADC.
 */
typedef struct {
    int32_t s;    /**< ~ 640 sin(t - 1), Q16 counts */
    int32_t c;    /**< ~ 640 cos(t - 1), Q16 counts */
    uint32_t rng; /**< xorshift32 state */
} bench_input_t;

static void input_init(bench_input_t *in)
{
    in->s = -35293851; /* round(640 * 65536 * sin(-1)) */
    in->c = 22661921;  /* round(640 * 65536 * cos(-1)) */
    in->rng = 0x2545F491UL;
}

static uint32_t xorshift32(uint32_t *state)
{
    uint32_t x = *state;
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    *state = x;
    return x;
}

static fj_sensor_sample_t input_next(bench_input_t *in)
{
    fj_sensor_sample_t raw;
    const int32_t link = in->s / 65536;
    const int32_t swing_c = in->c / 65536;
    const uint32_t r = xorshift32(&in->rng);
    const int32_t motor_jitter = (int32_t)(r & 3U) - 1;      /* -1 .. 2 counts */
    const int32_t adc_jitter = (int32_t)((r >> 8) & 7U) - 3; /* -3 .. 4 codes */
    raw.link_counts = link;
    raw.motor_counts = 70 * (link + 24 + swing_c / 32) + motor_jitter;
    raw.current_code = (uint16_t)(2048 + swing_c / 2 + adc_jitter); /* 1725 .. 2372 */
    /* Minsky's circle: s' = s + e c, c' = c - e s' with e = 66 / 65536 per step. */
    in->s += (int32_t)(((int64_t)in->c * 66) / 65536);
    in->c -= (int32_t)(((int64_t)in->s * 66) / 65536);
    return raw;
}

typedef struct {
    uint32_t u_hash;
    uint32_t signals_hash;
    uint32_t errors;
    uint32_t saturated;
    fj_status_t first_error;
    uint32_t stack_bytes; /**< Cortex-M only: deepest stack use below run()'s frame */
} bench_result_t;

#if defined(__arm__)
/*
 * Stack use on Cortex-M: before the steps, paint the 4 KiB below run()'s stack pointer; after them,
 * the lowest word no longer painted marks the deepest call (fj_loop_step, the deepest callee of
 * the loop, or fj_signals_read). Nothing else runs on this stack: semihosting has no interrupts.
 */
#define BENCH_STACK_WINDOW 4096U
#define BENCH_STACK_PAINT  0xA5A5A5A5UL

static uintptr_t stack_pointer(void)
{
    uintptr_t sp;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    return sp;
}

static void stack_paint(uintptr_t sp)
{
    volatile uint32_t *p = (volatile uint32_t *)(sp - BENCH_STACK_WINDOW);
    for (uint32_t i = 0U; i < (BENCH_STACK_WINDOW - 64U) / 4U; i++) { /* 64 B for this call */
        p[i] = (uint32_t)BENCH_STACK_PAINT;
    }
}

static uint32_t stack_used(uintptr_t sp)
{
    const volatile uint32_t *p = (const volatile uint32_t *)(sp - BENCH_STACK_WINDOW);
    uint32_t i = 0U;
    while ((i < BENCH_STACK_WINDOW / 4U) && (p[i] == (uint32_t)BENCH_STACK_PAINT)) {
        i++;
    }
    return BENCH_STACK_WINDOW - 4U * i; /* BENCH_STACK_WINDOW: the whole window was used */
}
#endif

/* One run of `steps` steps from fj_loop_init(); the loop ends in *loop for the final report.
 * Without `signals`, signals_hash is not computed (timed runs measure the steps, not the hash). */
static int run(fj_loop_t *loop, const fj_config_t *cfg, unsigned long steps, int signals_on, int trace,
               bench_result_t *res)
{
    float signals[BENCH_MAX_SIGNALS];
    const uint32_t n_signals = fj_signal_count();
    bench_input_t in;
    memset(res, 0, sizeof *res);
    res->u_hash = (uint32_t)FNV_OFFSET;
    res->signals_hash = (uint32_t)FNV_OFFSET;
    res->first_error = FJ_OK;
    if ((n_signals > BENCH_MAX_SIGNALS) || (fj_loop_init(loop, cfg) != FJ_OK)) {
        return 1;
    }
    const float u_max = cfg->controller.u_N;
    input_init(&in);
#if defined(__arm__)
    const uintptr_t sp = stack_pointer();
    if (trace == 0) {
        stack_paint(sp);
    }
#endif
    fj_bench_mark(); /* the empty window: the cost of the bracketing alone */
    fj_bench_mark();
    for (unsigned long k = 0UL; k < steps; k++) {
        const fj_sensor_sample_t raw = input_next(&in);
        float u = 0.0F;
        fj_bench_mark();
        const fj_status_t st = fj_loop_step(loop, &raw, &u);
        fj_bench_mark();
        if (st != FJ_OK) {
            if (res->errors == 0U) {
                res->first_error = st;
            }
            res->errors++;
        }
        if ((u >= u_max) || (u <= -u_max)) {
            res->saturated++;
        }
        res->u_hash = fnv_word(res->u_hash, float_bits(u));
        if (signals_on != 0) {
            const uint32_t n = fj_signals_read(loop, signals, n_signals);
            for (uint32_t i = 0U; i < n; i++) {
                res->signals_hash = fnv_word(res->signals_hash, float_bits(signals[i]));
            }
            if (trace != 0) {
                printf("trace %lu %08lx", k, (unsigned long)float_bits(u));
                for (uint32_t i = 0U; (trace > 1) && (i < n); i++) {
                    printf(" %08lx", (unsigned long)float_bits(signals[i]));
                }
                printf("\n");
            }
        }
    }
#if defined(__arm__)
    res->stack_bytes = (trace == 0) ? stack_used(sp) : 0U;
#endif
    return 0;
}

/* mac=N: the authentication candidates on N frames of the shape the drive's frames will have. */
static int run_mac(unsigned long frames)
{
    static const uint8_t key[16] = {0x0f, 0x1e, 0x2d, 0x3c, 0x4b, 0x5a, 0x69, 0x78,
                                    0x87, 0x96, 0xa5, 0xb4, 0xc3, 0xd2, 0xe1, 0xf0};
    static bench_cmac_t cmac;
    fj_secoc_tx_t tx;
    fj_secoc_rx_t rx;
    uint8_t msg[14];
    uint8_t tag[16];
    uint8_t trailer[FJ_SECOC_TRAILER_BYTES];
    uint32_t rng = 0x2545F491UL;
    uint32_t sip_hash = (uint32_t)FNV_OFFSET;
    uint32_t cmac_hash = (uint32_t)FNV_OFFSET;
    unsigned long ok = 0UL;
    unsigned long words_differ = 0UL;

    fj_secoc_tx_init(&tx, key, 0U);
    fj_bench_mark(); /* the empty window */
    fj_bench_mark();
    fj_bench_mark();
    fj_secoc_rx_init(&rx, key, 8U);
    fj_bench_mark();
    fj_bench_mark();
    bench_cmac_init(&cmac, key);
    fj_bench_mark();
    rx.synced = true; /* as after a resync */
    for (int pass = 0; pass < 5; pass++) {
        rx.highest = tx.last;
        for (unsigned long k = 0UL; k < frames; k++) {
            for (unsigned i = 0U; i < sizeof msg; i++) {
                msg[i] = (uint8_t)xorshift32(&rng);
            }
            if (pass == 2) { /* the frame verify checks: the sender's next one */
                (void)fj_secoc_protect(&tx, 0x022U, &msg[2], 8U, trailer);
            }
            uint64_t h = 0U;
            fj_secoc_status_t st = FJ_SECOC_OK;
            /* pass 4: the same 14 bytes as SipHash's two words, as fj_secoc_mac builds them */
            uint64_t m0 = 0U;
            uint64_t m1 = (uint64_t)sizeof msg << 56U;
            for (unsigned i = 0U; i < 8U; i++) {
                m0 |= (uint64_t)msg[i] << (8U * i);
                m1 |= (i < sizeof msg - 8U) ? ((uint64_t)msg[8U + i] << (8U * i)) : 0U;
            }
            fj_bench_mark();
            switch (pass) {
            case 0:
                h = fj_siphash24(&rx.key, msg, sizeof msg);
                break;
            case 1:
                st = fj_secoc_protect(&tx, 0x022U, &msg[2], 8U, trailer);
                break;
            case 2:
                st = fj_secoc_verify(&rx, 0x022U, &msg[2], 8U, trailer);
                break;
            case 3:
                bench_cmac(&cmac, msg, sizeof msg, tag);
                break;
            default:
                h = fj_siphash24_words(&rx.key, m0, m1);
                break;
            }
            fj_bench_mark();
            if (pass == 0) {
                sip_hash = fnv_word(fnv_word(sip_hash, (uint32_t)h), (uint32_t)(h >> 32U));
            } else if (pass == 2) {
                ok += (st == FJ_SECOC_OK) ? 1UL : 0UL;
            } else if (pass == 4) {
                words_differ += (h != fj_siphash24(&rx.key, msg, sizeof msg)) ? 1UL : 0UL;
            } else if (pass == 3) {
                for (unsigned i = 0U; i < sizeof tag; i += 4U) {
                    const uint32_t w = (uint32_t)tag[i] | ((uint32_t)tag[i + 1U] << 8U) |
                                       ((uint32_t)tag[i + 2U] << 16U) | ((uint32_t)tag[i + 3U] << 24U);
                    cmac_hash = fnv_word(cmac_hash, w);
                }
            }
        }
    }
    printf("fj_bench mac frames=%lu\n", frames);
    printf("mac_frames %lu\n", frames);
    printf("siphash_hash 0x%08lx\n", (unsigned long)sip_hash);
    printf("cmac_hash 0x%08lx\n", (unsigned long)cmac_hash);
    printf("secoc_verified %lu\n", ok);
    printf("siphash_words_differ %lu\n", words_differ);
    printf("sizeof_fj_secoc_rx_t %lu\n", (unsigned long)sizeof(fj_secoc_rx_t));
    printf("sizeof_bench_cmac_t %lu\n", (unsigned long)sizeof(bench_cmac_t));
    return ((ok == frames) && (words_differ == 0UL)) ? 0 : 1;
}

/* tick_auth: the host's side of the resync (the drive challenges, the host answers), outside the
 * windows; the host's freshness then secures every frame it sends. */
static bool tick_resync(fj_drive_t *drive, fj_secoc_tx_t *host_tx, uint8_t node)
{
    fj_can_frame_t out[FJ_DRIVE_MAX_TX];
    fj_drive_challenge(drive, 0x5EC0C001UL);
    const size_t n = fj_drive_poll(drive, out, FJ_DRIVE_MAX_TX);
    for (size_t i = 0U; i < n; i++) {
        if ((out[i].id & FJ_PROTO_CMD_MASK) == FJ_PROTO_CMD_DRIVE_RESYNC_REQUEST) {
            fj_can_frame_t answer;
            answer.id = FJ_PROTO_CAN_ID(node, FJ_PROTO_CMD_HOST_RESYNC);
            answer.dlc = (uint8_t)FJ_PROTO_FD_LENGTH;
            if (fj_secoc_tx_answer(host_tx, (uint16_t)out[i].id, out[i].data, FJ_PROTO_DLC, &out[i].data[FJ_PROTO_DLC],
                                   (uint16_t)answer.id, answer.data, &answer.data[FJ_PROTO_DLC]) != FJ_SECOC_OK) {
                return false;
            }
            (void)fj_drive_receive(drive, &answer);
        }
    }
    return !fj_drive_needs_resync(drive);
}

/* The host's side of the drive tick (the emulator's): one sender (an E2E counter per command) and,
 * with a key, its freshness. */
typedef struct {
    fj_proto_tx_t tx;
    fj_secoc_tx_t sec;
    bool auth;
} bench_host_t;

/* One frame of the host's: msg (its node and cmd set here) encoded with E2E and, with a key,
 * secured (its trailer, CAN FD length). */
static bool host_frame(bench_host_t *host, fj_proto_cmd_t cmd, fj_proto_msg_t *msg, fj_can_frame_t *frame)
{
    msg->node = host->tx.node;
    msg->cmd = cmd;
    if (fj_proto_tx_encode(&host->tx, msg, frame) != FJ_PROTO_OK) {
        return false;
    }
    if (!host->auth) {
        return true;
    }
    frame->dlc = (uint8_t)FJ_PROTO_FD_LENGTH;
    return fj_secoc_protect(&host->sec, (uint16_t)frame->id, frame->data, FJ_PROTO_DLC, &frame->data[FJ_PROTO_DLC]) ==
           FJ_SECOC_OK;
}

/* SensorAux every 10th period (AUX_DIVIDER of emulator/flexjoint/plant/timing.py), from period 0. */
#define BENCH_AUX_DIVIDER   10UL
#define BENCH_PERIOD_FRAMES 3U /**< Sensor, SensorAux, Sync */

/* What one period's frames carry besides the sample. */
typedef struct {
    float bus_voltage;  /**< SensorAux: the scenario's actuator.supply_v, V */
    uint32_t period_us; /**< Sync: time_us = k period_us */
    bool lockstep;      /**< Sync last, as in a lockstep period */
} bench_period_t;

/* The frames the emulator sends at the start of period k (timing.py's period_frames), in its order,
 * into frames[]: Sensor (raw), SensorAux in every BENCH_AUX_DIVIDER-th period, Sync in lockstep.
 * Returns how many, 0 if one could not be encoded or secured. */
static size_t period_frames(bench_host_t *host, const bench_period_t *p, unsigned long k, const fj_sensor_sample_t *raw,
                            fj_can_frame_t frames[BENCH_PERIOD_FRAMES])
{
    fj_proto_msg_t msg;
    size_t n = 0U;
    memset(&msg, 0, sizeof msg);
    msg.u.sensor.link_counts = raw->link_counts;
    msg.u.sensor.motor_counts = raw->motor_counts;
    msg.u.sensor.current_code = raw->current_code;
    bool ok = host_frame(host, FJ_CMD_SENSOR, &msg, &frames[n++]);
    if ((k % BENCH_AUX_DIVIDER) == 0UL) {
        memset(&msg, 0, sizeof msg);
        msg.u.sensor_aux.bus_voltage = p->bus_voltage;
        ok = ok && host_frame(host, FJ_CMD_SENSOR_AUX, &msg, &frames[n++]);
    }
    if (p->lockstep) {
        memset(&msg, 0, sizeof msg);
        msg.u.sync.time_us = (uint32_t)k * p->period_us; /* wraps at 2^32 us, as on the wire */
        msg.u.sync.step = (uint16_t)k;
        ok = ok && host_frame(host, FJ_CMD_SYNC, &msg, &frames[n++]);
    }
    return ok ? n : 0U;
}

/* tick=N: the whole enabled drive, one period's frames in and one period out per window; auth: with
 * a key (every frame in verified, the VoltageCmd and Heartbeat secured), else E2E only (insecure). */
static int run_tick(const fj_drive_config_t *cfg, unsigned long periods, bool auth, const bench_period_t *period)
{
    static fj_drive_t drive;
    static const uint8_t key[FJ_SIPHASH_KEY_BYTES] = {0x0F, 0x1E, 0x2D, 0x3C, 0x4B, 0x5A, 0x69, 0x78,
                                                      0x87, 0x96, 0xA5, 0xB4, 0xC3, 0xD2, 0xE1, 0xF0};
    fj_drive_limits_t limits;
    fj_drive_limits_default(&limits);
    uint32_t bad = 0U;
    if (fj_drive_init(&drive, cfg, &limits, &bad) != FJ_OK) {
        printf("error fj_drive_init: wire index %lu\n", (unsigned long)bad);
        return 1;
    }
    static bench_host_t host;
    fj_proto_tx_init(&host.tx, (uint8_t)cfg->drive.node);
    fj_secoc_tx_init(&host.sec, key, 0U);
    host.auth = auth;
    if (auth) {
        fj_drive_set_key(&drive, key);
        if (!tick_resync(&drive, &host.sec, host.tx.node)) {
            printf("error tick_auth: the resync failed\n");
            return 1;
        }
    } else {
        fj_drive_allow_insecure(&drive);
    }
    bench_period_t p = *period;
    p.period_us = fj_drive_period_us(&drive);
    fj_can_frame_t in[BENCH_PERIOD_FRAMES];
    fj_can_frame_t out[FJ_DRIVE_MAX_TX];
    fj_proto_msg_t msg;
    const fj_proto_request_t requests[] = {FJ_REQ_READY, FJ_REQ_ENABLE};
    for (unsigned i = 0U; i < 2U; i++) {
        memset(&msg, 0, sizeof msg);
        msg.u.state_request.request = (uint8_t)requests[i];
        msg.u.state_request.seq = (uint8_t)(i + 1U);
        if (!host_frame(&host, FJ_CMD_STATE_REQUEST, &msg, &in[0])) {
            return 1;
        }
        (void)fj_drive_receive(&drive, &in[0]);
        (void)fj_drive_tick(&drive, out, FJ_DRIVE_MAX_TX);
    }
    bench_input_t input;
    input_init(&input);
    unsigned long frames_in = 0UL;
    unsigned long frames_out = 0UL;
    fj_bench_mark(); /* the empty window */
    fj_bench_mark();
    for (unsigned long k = 0UL; k < periods; k++) {
        const fj_sensor_sample_t raw = input_next(&input);
        const size_t n_in = period_frames(&host, &p, k, &raw, in);
        if (n_in == 0U) {
            return 1;
        }
        fj_bench_mark();
        for (size_t i = 0U; i < n_in; i++) {
            (void)fj_drive_receive(&drive, &in[i]);
        }
        const size_t n = fj_drive_tick(&drive, out, FJ_DRIVE_MAX_TX);
        fj_bench_mark();
        frames_in += (unsigned long)n_in;
        frames_out += (unsigned long)n;
    }
    const int enabled = (fj_drive_state(&drive) == FJ_STATE_ENABLED) ? 1 : 0;
    printf("fj_bench tick periods=%lu auth=%d lockstep=%d\n", periods, auth ? 1 : 0, p.lockstep ? 1 : 0);
    printf("tick_periods %lu\n", periods);
    printf("tick_auth %d\n", auth ? 1 : 0);
    printf("tick_lockstep %d\n", p.lockstep ? 1 : 0);
    printf("tick_bad_mac %lu\n", (unsigned long)fj_drive_auth_count(&drive, FJ_SECOC_BAD_MAC));
    printf("tick_frames_in %lu\n", frames_in);
    printf("tick_frames_out %lu\n", frames_out);
    printf("tick_enabled %d\n", enabled);
    return (enabled != 0) ? 0 : 1;
}

/* design=1: the core's work at ENABLE, one window each for the check and the loop's start. */
static int run_design(const fj_config_t *cfg, fj_loop_t *loop)
{
    fj_bench_mark(); /* the empty window */
    fj_bench_mark();
    fj_bench_mark();
    const fj_status_t checked = fj_config_check(cfg, NULL);
    fj_bench_mark();
    fj_bench_mark();
    const fj_status_t started = fj_loop_init(loop, cfg);
    fj_bench_mark();
    printf("fj_bench design scenario=lab\n");
    printf("design_check_status %d\n", (int)checked); /* fj_status_t: 0 is FJ_OK */
    printf("design_init_status %d\n", (int)started);
    printf("design_iterations %lu\n", (unsigned long)loop->obs.iterations);
    return ((checked == FJ_OK) && (started == FJ_OK)) ? 0 : 1;
}

static unsigned long arg_value(int argc, char **argv, const char *key, unsigned long fallback)
{
    const size_t len = strlen(key);
    for (int i = 1; i < argc; i++) {
        if ((strncmp(argv[i], key, len) == 0) && (argv[i][len] == '=')) {
            return strtoul(argv[i] + len + 1U, NULL, 10);
        }
    }
    return fallback;
}

int main(int argc, char **argv)
{
    static fj_drive_config_t cfg;
    static fj_loop_t loop;
    static float signals[BENCH_MAX_SIGNALS];
    bench_result_t res;
    const unsigned long steps = arg_value(argc, argv, "steps", BENCH_DEFAULT_STEPS);
    const unsigned long repeat = arg_value(argc, argv, "repeat", 5UL);
    const unsigned long timed = arg_value(argc, argv, "time", 0UL);
    const unsigned long trace = arg_value(argc, argv, "trace", 0UL);
    const unsigned long mac = arg_value(argc, argv, "mac", 0UL);
    const unsigned long tick = arg_value(argc, argv, "tick", 0UL);
    const unsigned long design = arg_value(argc, argv, "design", 0UL);
    const unsigned long tick_auth = arg_value(argc, argv, "tick_auth", 0UL);
    double best_s = -1.0;

    if (mac != 0UL) {
        return run_mac(mac);
    }
    if (configure(&cfg) != 0) {
        return 1;
    }
    if ((tick != 0UL) || (tick_auth != 0UL)) {
        const unsigned long bus_mv = arg_value(argc, argv, "bus_mv", 0UL);
        if ((bus_mv == 0UL) || (bus_mv > BENCH_BUS_MV_MAX)) {
            printf("error tick: bus_mv=M, the bus voltage in mV (1 .. %lu), is required\n", BENCH_BUS_MV_MAX);
            return 2;
        }
        const bench_period_t period = {(float)bus_mv / 1000.0F, 0U, arg_value(argc, argv, "lockstep", 0UL) != 0UL};
        return run_tick(&cfg, (tick != 0UL) ? tick : tick_auth, tick == 0UL, &period);
    }
    if (design != 0UL) {
        return run_design(&cfg.core, &loop);
    }
    for (unsigned long r = 0UL; (timed != 0UL) && (r < repeat); r++) {
        const clock_t t0 = clock();
        (void)run(&loop, &cfg.core, steps, 0, 0, &res);
        const double s = (double)(clock() - t0) / (double)CLOCKS_PER_SEC;
        best_s = ((best_s < 0.0) || (s < best_s)) ? s : best_s;
    }
    /* The reported run, every signal hashed (and traced if asked). */
    if (run(&loop, &cfg.core, steps, 1, (trace > 2UL) ? 2 : (int)trace, &res) != 0) {
        printf("error fj_loop_init: %s\n", fj_status_str(loop.last_status));
        return 1;
    }
    printf("fj_bench scenario=lab steps=%lu\n", steps);
#ifdef FJ_BENCH_PORTABLE_LIBM
    printf("libm portable\n"); /* bench_libm.c, linked with --wrap */
#else
    printf("libm system\n");
#endif
    printf("config_hash 0x%08lx\n", (unsigned long)config_hash(&cfg));
    printf("sizeof_fj_loop_t %lu\n", (unsigned long)sizeof(fj_loop_t));
    printf("sizeof_fj_config_t %lu\n", (unsigned long)sizeof(fj_config_t));
    printf("errors %lu\n", (unsigned long)res.errors);
    if (res.errors > 0U) {
        printf("first_error %s\n", fj_status_str(res.first_error));
    }
    printf("saturated_steps %lu\n", (unsigned long)res.saturated);
#if defined(__arm__)
    if (trace == 0UL) {
        printf("stack_bytes %lu\n", (unsigned long)res.stack_bytes);
    }
#endif
    printf("u_hash 0x%08lx\n", (unsigned long)res.u_hash);
    printf("signals_hash 0x%08lx\n", (unsigned long)res.signals_hash);
    const uint32_t n = fj_signals_read(&loop, signals, BENCH_MAX_SIGNALS);
    for (uint32_t i = 0U; i < n; i++) {
        printf("sig %s 0x%08lx\n", fj_signal_info(i)->name, (unsigned long)float_bits(signals[i]));
    }
    if (timed != 0UL) {
        printf("host_ns_per_step %.1f\n", best_s * 1e9 / (double)steps);
    }
    return (res.errors == 0U) ? 0 : 1;
}
