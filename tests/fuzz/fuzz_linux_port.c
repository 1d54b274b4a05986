/* fuzz_linux_port: fj-drive's port logic (firmware/ports/linux/fj_linux.c) on fuzzed frames and
 * fuzzed timing, through a fake fj_linux_io_t: the receive path (fj_linux_drain: struct can_frame as
 * the kernel gives them, in batches, reads of any size), control periods (fj_linux_tick with its
 * statistics and the timing the drive reports), the lockstep Sync watchdog (the host's periods
 * without a Sync, counted in drain, and the silence backstop), the lockstep loop's wake-ups
 * (fj_linux_lockstep: waits that time out or are interrupted) and the real-time deadlines.
 *
 * Invariants, after every op:
 * - fj_drive_invariants_hold(); fj_drive_voltage() finite and exactly 0 unless ENABLED;
 * - drain hands the drive exactly the whole-sized reads (frames_rx), reads until a short batch, and
 *   reports a Sync or a new Sensor only when the drive accepted one, and the host's periods going on
 *   (period) whenever it reports either; only in lockstep does drain count missed Syncs, and only
 *   when it saw an accepted Sensor frame (period), at most one a frame;
 * - every frame the port sends is classic with a DLC <= 8, or CAN FD (CANFD_FDF) of 12 bytes; frames_tx + tx_errors is every frame handed to send;
 *   a tick sends at most FJ_DRIVE_MAX_TX frames;
 * - the histograms count what was added (compute == the timed ticks: all of them, in lockstep one
 *   in FJ_LINUX_LOCKSTEP_SAMPLE; latency <= compute; period == ticks - 1);
 *   every percentile is a bin (< FJ_LINUX_HIST_BINS); ticks count one per fj_linux_tick;
 * - a lockstep wake-up reads every queued frame, reads the clock once (three times with a timed
 *   tick), waits with one blocking read or one io.wait, never both, blocking only with at least
 *   FJ_LINUX_RECV_WAIT_LEFT_NS left before the backstop's expiry; after it the backstop lies ahead
 *   of the clock if the drive was ENABLED;
 * - the silence backstop expires exactly when enabled and now >= its deadline, re-arms it to now +
 *   FJ_LINUX_SYNC_SILENCE_NS and counts a silence only while ENABLED and armed (a Sync since ENABLE,
 *   as the drive's watchdog); silences <= missed Syncs; the
 *   next real-time deadline is never before now (no burst of catch-up ticks) unless the
 *   clock is about to wrap.
 *
 * Input: byte 0 configuration (bit 0: lab gains, bit 1: lockstep), then ops, each an opcode byte (% OP_COUNT):
 *   FRAMES    n u8 (% 40), then n x (kind u8, id u32, dlc u8, data[8]): kind bit 0 = our node with a
 *             valid E2E CRC and counter (cmd = id % 32), bits 1-2 = the read's size (0: a classic
 *             frame, 1: short by one, 2: a CAN FD frame's 72 bytes, 3: 0); then fj_linux_drain
 *   TICK      flags u8 (bit 0: stamped by a Sensor frame, bit 1: report timing), step u32 ns
 *             (the clock's advance per read)
 *   CLOCK     step u32 ns, or (step 0) a jump of u32 << 20 ns
 *   SYNC      flags u8 (bit 0: enabled)
 *   LATE      mode u8 (% 3), back u32 (the deadline, ns before or after now)
 *   DEADLINE  mode u8 (% 3), flags u8 (bit 0: sensor tick), deadline u32 (ns after now, or before)
 *   SEND_FAIL fails u8 (the next sends report at most fails % 8 frames sent, 255: an error)
 *   STEP      flags u8 (bit 0: a wait with nothing to read is interrupted, EINTR), then as FRAMES
 *             (the frames queued); then fj_linux_lockstep */
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "fj_drive.h"
#include "fj_e2e.h"
#include "fj_fuzz.h"
#include "fj_lab_config.h"
#include "fj_linux.h"

enum { OP_FRAMES, OP_TICK, OP_CLOCK, OP_SYNC, OP_LATE, OP_DEADLINE, OP_SEND_FAIL, OP_STEP, OP_COUNT };

#define MAX_QUEUE 64U

typedef struct {
    struct canfd_frame frames[MAX_QUEUE];
    unsigned int len[MAX_QUEUE];
    unsigned int queued, next, reads, waiting_reads, waits, clocks;
    bool interrupt; /* a wait with nothing to read: a signal ends it at once (EINTR), else it times out */
    uint64_t now, step;
    uint64_t sent_max;
    int send_limit; /* -1: every frame goes out */
} fake_t;

static fake_t fake;
static fj_drive_t drive;
static fj_linux_port_t port;
static fj_proto_tx_t host;

/* A wait with nothing to read: interrupted at once, or timed out after timeout_ns. */
static void fake_nothing_came(fake_t *k, uint64_t timeout_ns) { k->now += k->interrupt ? 0U : timeout_ns; }

static int fake_recv(void *ctx, struct canfd_frame *f, unsigned int *len, unsigned int max, bool wait)
{
    fake_t *k = ctx;
    FJ_FUZZ_CHECK(max == FJ_LINUX_RX_BATCH);
    FJ_FUZZ_CHECK(!wait || k->reads == 0U); /* only a drain's first read waits */
    k->reads++;
    k->waiting_reads += wait ? 1U : 0U;
    if (wait && (k->next == k->queued)) {
        fake_nothing_came(k, FJ_LINUX_RECV_WAIT_NS);
    }
    unsigned int n = 0U;
    while ((n < max) && (k->next < k->queued)) {
        f[n] = k->frames[k->next];
        len[n] = k->len[k->next];
        n++;
        k->next++;
    }
    k->now += k->step;
    return (n == 0U) ? -1 : (int)n; /* an empty queue: recvmmsg's -1 (EAGAIN) */
}

static bool fake_wait(void *ctx, uint64_t timeout_ns)
{
    fake_t *k = ctx;
    k->waits++;
    if (k->next == k->queued) {
        fake_nothing_came(k, timeout_ns);
        return false;
    }
    return true;
}

static int fake_send(void *ctx, const struct canfd_frame *f, unsigned int n)
{
    fake_t *k = ctx;
    FJ_FUZZ_CHECK(n >= 1U && n <= FJ_DRIVE_MAX_TX);
    for (unsigned int i = 0U; i < n; i++) {
        FJ_FUZZ_CHECK((f[i].len <= 8U && f[i].flags == 0U) ||
                      (f[i].len == FJ_PROTO_FD_LENGTH && (f[i].flags & CANFD_FDF) != 0U));
    }
    k->sent_max = (n > k->sent_max) ? n : k->sent_max;
    if (k->send_limit < 0) {
        return (int)n;
    }
    if (k->send_limit == 255) {
        return -1;
    }
    return (k->send_limit < (int)n) ? k->send_limit : (int)n;
}

static uint32_t fake_nonce(void *ctx)
{
    fake_t *k = ctx;
    return (uint32_t)(k->now ^ (k->now >> 32U));
}

static uint64_t fake_now(void *ctx)
{
    fake_t *k = ctx;
    k->clocks++;
    k->now += k->step;
    return k->now;
}

static void check_drive(void)
{
    FJ_FUZZ_CHECK(fj_drive_invariants_hold(&drive));
    const float u = fj_drive_voltage(&drive);
    FJ_FUZZ_CHECK(isfinite(u));
    FJ_FUZZ_CHECK((fj_drive_state(&drive) == FJ_STATE_ENABLED) || fj_fuzz_is_zero(u));
}

static void check_stats(void)
{
    const fj_linux_stats_t *s = &port.stats;
    const uint64_t timed =
        port.lockstep ? (s->ticks + FJ_LINUX_LOCKSTEP_SAMPLE - 1U) / FJ_LINUX_LOCKSTEP_SAMPLE : s->ticks;
    FJ_FUZZ_CHECK(s->compute.count == timed);
    FJ_FUZZ_CHECK(s->latency.count <= timed);
    FJ_FUZZ_CHECK(s->period.count == ((s->ticks > 0U) ? s->ticks - 1U : 0U));
    FJ_FUZZ_CHECK(s->sync_missed_max <= s->sync_missed);
    FJ_FUZZ_CHECK(s->sync_silences <= s->sync_missed);
}

static void check_percentiles(void) /* at the end: a percentile walks 20000 bins */
{
    const fj_linux_stats_t *s = &port.stats;
    const fj_linux_hist_t *h[] = {&s->latency, &s->compute, &s->period, &s->lateness};
    for (size_t i = 0U; i < sizeof h / sizeof h[0]; i++) {
        FJ_FUZZ_CHECK(fj_linux_hist_percentile(h[i], 0.5) < FJ_LINUX_HIST_BINS);
        FJ_FUZZ_CHECK(fj_linux_hist_percentile(h[i], 0.99) < FJ_LINUX_HIST_BINS);
    }
}

static void queue_frame(fj_fuzz_in_t *in)
{
    const uint8_t kind = fj_fuzz_u8(in);
    struct canfd_frame f;
    memset(&f, 0, sizeof f);
    f.can_id = fj_fuzz_u32(in);
    f.len = fj_fuzz_u8(in);
    for (size_t i = 0U; i < 8U; i++) {
        f.data[i] = fj_fuzz_u8(in);
    }
    if ((kind & 1U) != 0U) { /* ours, E2E-valid: reaches the decoders and the drive's state machine */
        const uint32_t cmd = f.can_id & FJ_PROTO_CMD_MASK;
        f.can_id = FJ_PROTO_CAN_ID(fj_drive_node(&drive), cmd);
        f.len = FJ_PROTO_DLC;
        const uint8_t counter = (cmd < FJ_PROTO_CMD_COUNT) ? fj_e2e_tx_next(&host.tx[cmd]) : 0U;
        fj_e2e_protect((uint16_t)f.can_id, counter, f.data, FJ_PROTO_DLC);
    }
    static const unsigned int sizes[4] = {(unsigned int)CAN_MTU, (unsigned int)CAN_MTU - 1U, (unsigned int)CANFD_MTU,
                                          0U};
    if (fake.queued < MAX_QUEUE) {
        fake.frames[fake.queued] = f;
        fake.len[fake.queued] = sizes[(kind >> 1U) & 3U];
        fake.queued++;
    }
}

static void queue_frames(fj_fuzz_in_t *in)
{
    const uint8_t n = (uint8_t)(fj_fuzz_u8(in) % 40U);
    for (uint8_t i = 0U; i < n; i++) {
        queue_frame(in);
    }
}

static void drain(void)
{
    unsigned int whole = 0U;
    for (unsigned int i = fake.next; i < fake.queued; i++) {
        whole += ((fake.len[i] == (unsigned int)CAN_MTU) || (fake.len[i] == (unsigned int)CANFD_MTU)) ? 1U : 0U;
    }
    const unsigned int pending = fake.queued - fake.next;
    const uint64_t rx_before = port.stats.frames_rx;
    const uint64_t missed_before = port.stats.sync_missed;
    const uint32_t rejected_before = fj_drive_frames_rejected(&drive);
    fake.reads = 0U;
    const fj_linux_rx_t r = fj_linux_drain(&port, false);
    FJ_FUZZ_CHECK(port.stats.frames_rx - rx_before == whole);
    FJ_FUZZ_CHECK(fake.next == fake.queued);                       /* read until the queue was empty */
    FJ_FUZZ_CHECK(fake.reads == pending / FJ_LINUX_RX_BATCH + 1U); /* full batches, then a short one */
    FJ_FUZZ_CHECK(!r.sensor || port.sample_pending);
    FJ_FUZZ_CHECK((!r.sensor && !r.sync) || r.period);
    FJ_FUZZ_CHECK(port.stats.sync_missed - missed_before <= ((port.lockstep && r.period) ? whole : 0U));
    if (whole == 0U) {
        FJ_FUZZ_CHECK(!r.sensor && !r.sync && fj_drive_frames_rejected(&drive) == rejected_before);
    }
    fake.queued = 0U;
    fake.next = 0U;
}

/* A wake-up of the lockstep loop (fj_linux_lockstep) on the queued frames. */
static void step(void)
{
    const bool enabled = fj_drive_state(&drive) == FJ_STATE_ENABLED;
    const uint64_t deadline = enabled ? port.sync_deadline : fake.now + FJ_LINUX_IDLE_WAIT_NS;
    const uint64_t left = (deadline > fake.now) ? deadline - fake.now : 0U;
    const uint64_t ticks = port.stats.ticks, timed = port.stats.compute.count, wakeups = port.stats.wakeups;
    fake.reads = fake.waiting_reads = fake.waits = fake.clocks = 0U;
    const uint64_t t = fj_linux_lockstep(&port, fake.now);
    FJ_FUZZ_CHECK(port.stats.wakeups == wakeups + 1U);
    FJ_FUZZ_CHECK(t == fake.now);                           /* the clock's last reading */
    FJ_FUZZ_CHECK(fake.next == fake.queued);                /* every queued frame read */
    FJ_FUZZ_CHECK((fake.waiting_reads + fake.waits) == 1U); /* one wait, of one kind */
    FJ_FUZZ_CHECK((fake.waiting_reads == 1U) == (left >= FJ_LINUX_RECV_WAIT_LEFT_NS));
    FJ_FUZZ_CHECK(port.stats.ticks - ticks <= 1U);
    FJ_FUZZ_CHECK(fake.clocks == 1U + 2U * (unsigned int)(port.stats.compute.count - timed));
    FJ_FUZZ_CHECK(!enabled || (port.sync_deadline > t) || (t > UINT64_MAX / 2U)); /* unless about to wrap */
    fake.interrupt = false;
    fake.queued = 0U;
    fake.next = 0U;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fj_fuzz_in_t in = {data, size, 0U};
    memset(&fake, 0, sizeof fake);
    fake.now = 1000000000ULL;
    fake.send_limit = -1;
    static fj_drive_t initialised[2]; /* the default and the lab configuration, initialised once: the
                                         observer's init takes milliseconds, the port is what is fuzzed */
    static bool ready = false;
    if (!ready) {
        for (size_t i = 0U; i < 2U; i++) {
            fj_drive_config_t cfg;
            fj_drive_config_default(&cfg);
            if (i == 1U) {
                fj_apply_lab_drive_config(&cfg);
            }
            fj_drive_limits_t limits;
            fj_drive_limits_default(&limits);
            FJ_FUZZ_CHECK(fj_drive_init(&initialised[i], &cfg, &limits, NULL) == FJ_OK);
        }
        ready = true;
    }
    const uint8_t config = fj_fuzz_u8(&in);
    drive = initialised[config & 1U];
    fj_proto_tx_init(&host, fj_drive_node(&drive));
    const fj_linux_io_t io = {&fake, fake_recv, fake_wait, fake_send, fake_now, fake_nonce};
    fj_linux_port_init(&port, &drive, &io, (config & 2U) != 0U);
    while (fj_fuzz_more(&in)) {
        const uint8_t op = (uint8_t)(fj_fuzz_u8(&in) % OP_COUNT);
        const uint64_t handed_before = port.stats.frames_tx + port.stats.tx_errors;
        const uint64_t period_ns = fj_linux_period_ns(&drive);
        switch (op) {
        case OP_FRAMES: {
            queue_frames(&in);
            drain();
            break;
        }
        case OP_STEP:
            fake.interrupt = (fj_fuzz_u8(&in) & 1U) != 0U;
            queue_frames(&in);
            step();
            break;
        case OP_TICK: {
            const uint8_t flags = fj_fuzz_u8(&in);
            fake.step = fj_fuzz_u32(&in);
            const uint64_t ticks = port.stats.ticks;
            const uint64_t t0 = fake.now;
            const uint64_t t1 = fj_linux_tick(&port, t0, ((flags & 1U) != 0U) ? t0 : 0U, (flags & 2U) != 0U);
            FJ_FUZZ_CHECK(port.stats.ticks == ticks + 1U && t1 == fake.now && !port.sample_pending);
            FJ_FUZZ_CHECK(port.last_tick_ns == t0);
            fake.step = 0U;
            break;
        }
        case OP_CLOCK: {
            const uint32_t step = fj_fuzz_u32(&in);
            fake.now += (step != 0U) ? step : ((uint64_t)fj_fuzz_u32(&in) << 20U);
            break;
        }
        case OP_SYNC: {
            const bool enabled = (fj_fuzz_u8(&in) & 1U) != 0U;
            const uint64_t deadline = port.sync_deadline;
            const uint64_t silences = port.stats.sync_silences;
            const bool counted = port.sync_armed && (fj_drive_state(&drive) == FJ_STATE_ENABLED);
            const bool expired = fj_linux_sync_timer(&port, enabled, fake.now);
            FJ_FUZZ_CHECK(expired == (enabled && fake.now >= deadline));
            FJ_FUZZ_CHECK(port.sync_deadline == (expired ? fake.now + FJ_LINUX_SYNC_SILENCE_NS : deadline));
            FJ_FUZZ_CHECK(port.stats.sync_silences == silences + ((expired && counted) ? 1U : 0U));
            break;
        }
        case OP_LATE: {
            const fj_linux_clock_t mode = (fj_linux_clock_t)(fj_fuzz_u8(&in) % 3U);
            const uint32_t back = fj_fuzz_u32(&in);
            const uint64_t count = port.stats.lateness.count;
            fj_linux_late(&port, mode, fake.now, fake.now - back, period_ns);
            FJ_FUZZ_CHECK(port.stats.lateness.count == count + 1U);
            break;
        }
        case OP_DEADLINE: {
            const fj_linux_clock_t mode = (fj_linux_clock_t)(fj_fuzz_u8(&in) % 3U);
            const bool sensor_tick = (fj_fuzz_u8(&in) & 1U) != 0U;
            const uint32_t off = fj_fuzz_u32(&in);
            const uint64_t deadline = ((off & 1U) != 0U) ? fake.now + off : fake.now - off;
            const uint64_t next = fj_linux_next_deadline(mode, sensor_tick, deadline, fake.now, fake.now, period_ns);
            FJ_FUZZ_CHECK(next >= fake.now); /* never behind the clock: no catch-up burst */
            break;
        }
        case OP_SEND_FAIL: {
            const uint8_t fails = fj_fuzz_u8(&in);
            fake.send_limit = (fails == 255U) ? 255 : (int)(fails % 8U);
            break;
        }
        default:
            break;
        }
        FJ_FUZZ_CHECK(fake.sent_max <= FJ_DRIVE_MAX_TX);
        FJ_FUZZ_CHECK(port.stats.frames_tx + port.stats.tx_errors >= handed_before);
        check_drive();
        check_stats();
    }
    check_percentiles();
    static FILE *sink = NULL;
    if (sink == NULL) {
        sink = fopen("/dev/null", "w");
    }
    if (sink != NULL) {
        fj_linux_write_stats(sink, &port.stats, &drive);
    }
    return 0;
}
