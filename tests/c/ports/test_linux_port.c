/* The Linux port's lockstep Sync watchdog (firmware/ports/linux/fj_linux.c), through its API with a
 * fake fj_linux_io_t: frames in as the socket gives them, the clock set by the test, the frames the
 * port sends kept. tests/fuzz/fuzz_linux_port.c fuzzes the same functions against invariants; here
 * each branch of the watchdog is shown doing what fj_linux.h says:
 * - a Sensor frame after another with no Sync between them is one missed Sync (in lockstep only,
 *   whatever the clock does, frame by frame within a batch); a Sync restarts the count;
 * - frames the drive refuses (a repeated counter, a bad CRC, another node's) count nothing;
 * - the silence backstop: FJ_LINUX_SYNC_SILENCE_NS without a frame is one more missed Sync, only
 *   while ENABLED and armed (a Sync since ENABLE, as the drive's watchdog), re-armed from when it
 *   was seen;
 * - both kinds add up to the board's one limit (limits.sync_timeout_periods, fj-drive's default 5),
 *   which latches SYNC_TIMEOUT at 0 V and sends its Heartbeat at once;
 * - a wake-up of the lockstep loop (fj_linux_lockstep): a period in three calls of the I/O (a waiting
 *   read, the clock, the send), the tick timed one period in FJ_LINUX_LOCKSTEP_SAMPLE, a read that
 *   times out or is interrupted (EINTR) counting nothing, and the backstop expiring exactly when due.
 *   The fake counts every I/O call as fj-drive's socket I/O counts its system calls. */
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "fj_drive.h"
#include "fj_lab_config.h"
#include "fj_linux.h"
#include "fj_test.h"

#define NODE      1U
#define MAX_QUEUE 32U
#define MAX_SENT  64U

typedef struct {
    struct canfd_frame queue[MAX_QUEUE];
    unsigned int queued, next;
    uint64_t now;
    fj_can_frame_t sent[MAX_SENT];
    unsigned int n_sent;
    bool interrupt; /* the next wait with nothing pending: a signal, at once (EINTR) */
    unsigned int recvs, waiting_recvs, waits, sends, clocks; /* the I/O's calls (system calls in fj-drive) */
    uint64_t waited_ns;                                      /* the last io.wait's timeout */
} fake_t;

static fake_t fake;
static fj_drive_t drive;
static fj_linux_port_t port;
static fj_proto_tx_t host;

/* A wait with nothing to read: interrupted at once, or timed out after timeout_ns (the clock moves). */
static void fake_nothing_came(fake_t *k, uint64_t timeout_ns)
{
    if (k->interrupt) {
        k->interrupt = false;
        return;
    }
    k->now += timeout_ns;
}

static int fake_recv(void *ctx, struct canfd_frame *f, unsigned int *len, unsigned int max, bool wait)
{
    fake_t *k = ctx;
    k->recvs++;
    k->waiting_recvs += wait ? 1U : 0U;
    if (wait && (k->next == k->queued)) {
        fake_nothing_came(k, FJ_LINUX_RECV_WAIT_NS);
    }
    unsigned int n = 0U;
    while ((n < max) && (k->next < k->queued)) {
        f[n] = k->queue[k->next++];
        len[n] = ((f[n].flags & CANFD_FDF) != 0U) ? (unsigned int)CANFD_MTU : (unsigned int)CAN_MTU;
        n++;
    }
    return (n == 0U) ? -1 : (int)n;
}

static bool fake_wait(void *ctx, uint64_t timeout_ns)
{
    fake_t *k = ctx;
    k->waits++;
    k->waited_ns = timeout_ns;
    if (k->next == k->queued) {
        fake_nothing_came(k, timeout_ns);
        return false;
    }
    return true;
}

static int fake_send(void *ctx, const struct canfd_frame *f, unsigned int n)
{
    fake_t *k = ctx;
    k->sends++;
    for (unsigned int i = 0U; (i < n) && (k->n_sent < MAX_SENT); i++) {
        fj_can_frame_t *out = &k->sent[k->n_sent++];
        out->id = f[i].can_id;
        out->dlc = f[i].len;
        memcpy(out->data, f[i].data, f[i].len);
    }
    return (int)n;
}

static uint64_t fake_now(void *ctx)
{
    fake_t *k = ctx;
    k->clocks++;
    return k->now;
}

/* The I/O's calls so far, and the counts forgotten. */
static unsigned int io_calls(void)
{
    const unsigned int n = fake.recvs + fake.waits + fake.sends + fake.clocks;
    fake.recvs = fake.waiting_recvs = fake.waits = fake.sends = fake.clocks = 0U;
    return n;
}

static uint32_t nonces; /* the fake RNG: 1, 2, 3, ... (never repeating, as a nonce must not) */

static uint32_t fake_nonce(void *ctx)
{
    (void)ctx;
    return ++nonces;
}

/* A drive with the lab configuration, the default limits, no key; a port in lockstep or not. */
static void start(bool lockstep)
{
    memset(&fake, 0, sizeof fake);
    fake.now = 1000000000ULL;
    fj_drive_config_t cfg;
    fj_drive_config_default(&cfg);
    fj_apply_lab_drive_config(&cfg);
    fj_drive_limits_t limits;
    fj_drive_limits_default(&limits);
    FJ_CHECK(fj_drive_init(&drive, &cfg, &limits, NULL) == FJ_OK);
    fj_drive_allow_insecure(&drive);
    fj_proto_tx_init(&host, NODE);
    const fj_linux_io_t io = {&fake, fake_recv, fake_wait, fake_send, fake_now, fake_nonce};
    fj_linux_port_init(&port, &drive, &io, lockstep);
    port.sync_deadline = fake.now + FJ_LINUX_SYNC_SILENCE_NS; /* as fj-drive's loop arms it */
}

/* Queues the host's next frame of cmd (its own E2E counter); returns it. */
static struct canfd_frame queue(fj_proto_msg_t *m)
{
    fj_can_frame_t f;
    m->node = (uint8_t)NODE;
    FJ_CHECK(fj_proto_tx_encode(&host, m, &f) == FJ_PROTO_OK);
    struct canfd_frame c;
    memset(&c, 0, sizeof c);
    c.can_id = f.id;
    c.len = f.dlc;
    memcpy(c.data, f.data, f.dlc);
    if (fake.queued < MAX_QUEUE) {
        fake.queue[fake.queued++] = c;
    }
    return c;
}

static void queue_raw(const struct canfd_frame *c)
{
    if (fake.queued < MAX_QUEUE) {
        fake.queue[fake.queued++] = *c;
    }
}

static struct canfd_frame queue_sensor(int32_t k)
{
    fj_proto_msg_t m;
    memset(&m, 0, sizeof m);
    m.cmd = FJ_CMD_SENSOR;
    m.u.sensor.link_counts = k;
    m.u.sensor.motor_counts = k;
    m.u.sensor.current_code = 2048U;
    return queue(&m);
}

static void queue_sync(uint16_t step)
{
    fj_proto_msg_t m;
    memset(&m, 0, sizeof m);
    m.cmd = FJ_CMD_SYNC;
    m.u.sync.step = step;
    m.u.sync.time_us = 1000U * step;
    (void)queue(&m);
}

static void queue_request(fj_proto_request_t req, uint8_t seq)
{
    fj_proto_msg_t m;
    memset(&m, 0, sizeof m);
    m.cmd = FJ_CMD_STATE_REQUEST;
    m.u.state_request.request = (uint8_t)req;
    m.u.state_request.seq = seq;
    (void)queue(&m);
}

static fj_linux_rx_t drain(void)
{
    const fj_linux_rx_t r = fj_linux_drain(&port, false);
    fake.queued = 0U;
    fake.next = 0U;
    FJ_CHECK(fj_drive_invariants_hold(&drive));
    return r;
}

/* One period of the host's, as the emulator sends it in lockstep: Sensor, Sync; then the tick. */
static void period(int32_t k)
{
    (void)queue_sensor(k);
    queue_sync((uint16_t)k);
    const fj_linux_rx_t r = drain();
    FJ_CHECK(r.sync && r.period);
    (void)fj_linux_tick(&port, fake.now, fake.now, false);
    fake.now += 1000000ULL;
}

/* ENABLED and the Sync watchdog armed (a Sync since ENABLE), the sent frames forgotten. */
static void enable_and_run(void)
{
    queue_request(FJ_REQ_READY, 1U);
    queue_request(FJ_REQ_ENABLE, 2U);
    (void)drain();
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_ENABLED);
    for (int32_t k = 1; k <= 3; k++) {
        period(k);
    }
    fake.n_sent = 0U;
}

/* Whether the port sent a Heartbeat saying FAULT with exactly the error bits errors. */
static bool sent_fault_heartbeat(uint16_t errors)
{
    for (unsigned int i = 0U; i < fake.n_sent; i++) {
        fj_proto_msg_t m;
        if ((fj_proto_decode(&fake.sent[i], (uint8_t)NODE, &m) == FJ_PROTO_OK) && (m.cmd == FJ_CMD_HEARTBEAT) &&
            (m.u.heartbeat.state == (uint8_t)FJ_STATE_FAULT) && (m.u.heartbeat.errors == errors)) {
            return true;
        }
    }
    return false;
}

/* Whether fj_linux_write_stats of the port says want (a piece of its JSON). */
static void check_stats_say(const char *want)
{
    FILE *f = tmpfile();
    FJ_CHECK(f != NULL);
    if (f != NULL) {
        fj_linux_write_stats(f, &port.stats, &drive);
        char text[4096];
        rewind(f);
        const size_t n = fread(text, 1U, sizeof text - 1U, f);
        text[n] = '\0';
        (void)fclose(f);
        FJ_CHECK_MSG(strstr(text, want) != NULL, "%s not in %s", want, text);
    }
}

static void test_the_default_limit_is_the_boards(void)
{
    fj_linux_options_t o;
    fj_drive_config_t cfg;
    fj_linux_options_default(&o, &cfg);
    fj_drive_limits_t board;
    fj_drive_limits_default(&board);
    FJ_CHECK_EQ_INT(o.limits.sync_timeout_periods, board.sync_timeout_periods);
    FJ_CHECK_EQ_INT(o.limits.sync_timeout_periods, 5);
}

/* The host's periods go on without their Syncs, with no time passing on the drive's clock at all:
 * the fifth Sensor frame after the last period's is the fifth missed Sync, SYNC_TIMEOUT at once. */
static void test_sensor_frames_without_a_sync_are_missed_periods(void)
{
    start(true);
    enable_and_run();
    const uint32_t limit = drive.limits.sync_timeout_periods;
    (void)queue_sensor(4); /* period 4 begins; its Sync does not come */
    FJ_CHECK(drain().period);
    FJ_CHECK_EQ_INT(port.stats.sync_missed, 0);
    for (uint32_t m = 1U; m < limit; m++) {
        (void)queue_sensor(4 + (int32_t)m);
        (void)drain();
        FJ_CHECK_EQ_INT(port.stats.sync_missed, m);
        FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_ENABLED);
    }
    FJ_CHECK(!sent_fault_heartbeat(FJ_PROTO_FAULT_SYNC_TIMEOUT));
    (void)queue_sensor(4 + (int32_t)limit);
    (void)drain();
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_FAULT);
    FJ_CHECK(fj_drive_errors(&drive) == FJ_PROTO_FAULT_SYNC_TIMEOUT);
    const float u = fj_drive_voltage(&drive);
    const float zero = 0.0F;
    FJ_CHECK(memcmp(&u, &zero, sizeof u) == 0);                  /* exactly 0 V */
    FJ_CHECK(sent_fault_heartbeat(FJ_PROTO_FAULT_SYNC_TIMEOUT)); /* at once, not at the next period */
    FJ_CHECK_EQ_INT(port.stats.sync_missed, limit);
    FJ_CHECK_EQ_INT(port.stats.sync_missed_max, limit);
    FJ_CHECK_EQ_INT(port.stats.sync_silences, 0);
    (void)queue_sensor(10); /* latched: no more counted (not ENABLED) */
    (void)drain();
    FJ_CHECK_EQ_INT(port.stats.sync_missed, limit);
}

/* Frame by frame in their order within one read: Sensor, Sync pairs in a batch count nothing, the
 * Sensor frames of a batch without a Sync count one each after the first. */
static void test_a_batch_is_counted_in_its_order(void)
{
    start(true);
    enable_and_run();
    for (int32_t k = 4; k < 8; k++) {
        (void)queue_sensor(k);
        queue_sync((uint16_t)k);
    }
    (void)drain();
    FJ_CHECK_EQ_INT(port.stats.sync_missed, 0);
    for (int32_t k = 8; k < 12; k++) {
        (void)queue_sensor(k);
    }
    (void)drain();
    FJ_CHECK_EQ_INT(port.stats.sync_missed, 3);
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_ENABLED);
}

/* A Sync restarts the count: four missed, one Sync, four missed never fault. */
static void test_a_sync_restarts_the_count(void)
{
    start(true);
    enable_and_run();
    for (int round = 0; round < 2; round++) {
        for (int32_t k = 0; k < 5; k++) {
            (void)queue_sensor(10 * round + k);
            (void)drain();
        }
        FJ_CHECK_EQ_INT(port.missed_run, 4);
        queue_sync((uint16_t)(20 + round));
        (void)drain();
        FJ_CHECK_EQ_INT(port.missed_run, 0);
    }
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_ENABLED);
    FJ_CHECK_EQ_INT(port.stats.sync_missed, 8);
    FJ_CHECK_EQ_INT(port.stats.sync_missed_max, 4);
}

/* Frames the drive refuses are no evidence of the host's periods: a repeated Sensor frame (its
 * counter again), one with a bad CRC, another node's. */
static void test_refused_frames_count_nothing(void)
{
    start(true);
    enable_and_run();
    const struct canfd_frame first = queue_sensor(4);
    (void)drain();
    const uint32_t rejected = fj_drive_frames_rejected(&drive);
    queue_raw(&first); /* a duplicate */
    struct canfd_frame bad = first;
    bad.data[0] ^= 0x5AU; /* the CRC byte */
    queue_raw(&bad);
    struct canfd_frame other = first;
    other.can_id = FJ_PROTO_CAN_ID(NODE + 1U, FJ_CMD_SENSOR);
    queue_raw(&other);
    const fj_linux_rx_t r = drain();
    FJ_CHECK(!r.period && !r.sensor && !r.sync);
    FJ_CHECK_EQ_INT(fj_drive_frames_rejected(&drive), rejected + 3U);
    FJ_CHECK_EQ_INT(port.stats.sync_missed, 0);
}

/* A port that is not in lockstep never counts a missed Sync (no Syncs there: Sensor frames only). */
static void test_no_count_outside_lockstep(void)
{
    start(false);
    queue_request(FJ_REQ_READY, 1U);
    queue_request(FJ_REQ_ENABLE, 2U);
    (void)drain();
    queue_sync(1U); /* even with a Sync before: a real-time port has no Sync watchdog */
    (void)drain();
    for (int32_t k = 0; k < 10; k++) {
        (void)queue_sensor(k);
        FJ_CHECK(drain().period);
    }
    FJ_CHECK_EQ_INT(port.stats.sync_missed, 0);
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_ENABLED);
}

/* Total silence: each FJ_LINUX_SYNC_SILENCE_NS without a frame is one missed Sync, re-armed from when
 * it was seen (a stall of any length counts one); only while ENABLED and armed; the board's limit of them
 * latches SYNC_TIMEOUT. */
static void test_the_silence_backstop(void)
{
    start(true);
    enable_and_run();
    const uint32_t limit = drive.limits.sync_timeout_periods;
    port.sync_deadline = fake.now + FJ_LINUX_SYNC_SILENCE_NS; /* the loop re-arms it after a period */
    FJ_CHECK(!fj_linux_sync_timer(&port, true, fake.now + FJ_LINUX_SYNC_SILENCE_NS - 1U));
    FJ_CHECK(!fj_linux_sync_timer(&port, false, fake.now + 10U * FJ_LINUX_SYNC_SILENCE_NS)); /* not ENABLED */
    FJ_CHECK_EQ_INT(port.stats.sync_missed, 0);
    fake.now += 3U * FJ_LINUX_SYNC_SILENCE_NS; /* a stall: counts once */
    FJ_CHECK(fj_linux_sync_timer(&port, true, fake.now));
    FJ_CHECK(port.sync_deadline == fake.now + FJ_LINUX_SYNC_SILENCE_NS);
    FJ_CHECK_EQ_INT(port.stats.sync_silences, 1);
    for (uint32_t m = 2U; m <= limit; m++) {
        FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_ENABLED);
        fake.now = port.sync_deadline;
        FJ_CHECK(fj_linux_sync_timer(&port, true, fake.now));
    }
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_FAULT);
    FJ_CHECK(fj_drive_errors(&drive) == FJ_PROTO_FAULT_SYNC_TIMEOUT);
    FJ_CHECK(sent_fault_heartbeat(FJ_PROTO_FAULT_SYNC_TIMEOUT));
    FJ_CHECK_EQ_INT(port.stats.sync_silences, limit);
    FJ_CHECK_EQ_INT(port.stats.sync_missed, limit);
    fake.now = port.sync_deadline;
    FJ_CHECK(fj_linux_sync_timer(&port, true, fake.now)); /* expires still, counts nothing in FAULT */
    FJ_CHECK_EQ_INT(port.stats.sync_silences, limit);
}

/* Before the first Sync after ENABLE the drive's watchdog is not armed (0 V, no period has run): the
 * port counts nothing either, silences or Sensor frames; the first Sync arms both. */
static void test_nothing_counts_before_the_first_sync(void)
{
    start(true);
    queue_request(FJ_REQ_READY, 1U);
    queue_request(FJ_REQ_ENABLE, 2U);
    (void)drain();
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_ENABLED && !port.sync_armed);
    for (int i = 0; i < 10; i++) {
        fake.now = port.sync_deadline;
        FJ_CHECK(fj_linux_sync_timer(&port, true, fake.now));
        (void)queue_sensor(i);
        (void)drain();
    }
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_ENABLED);
    FJ_CHECK_EQ_INT(port.stats.sync_missed, 0);
    FJ_CHECK_EQ_INT(port.stats.sync_silences, 0);
    queue_sync(1U);
    (void)drain();
    FJ_CHECK(port.sync_armed);
    queue_request(FJ_REQ_DISABLE, 3U); /* leaving ENABLED disarms it */
    (void)drain();
    FJ_CHECK(!port.sync_armed);
}

/* One mechanism: missed periods and silences add up to the one limit; the statistics say which. */
static void test_periods_and_silences_add_up(void)
{
    start(true);
    enable_and_run();
    const uint32_t limit = drive.limits.sync_timeout_periods;
    for (int32_t k = 0; k < 3; k++) { /* two missed periods */
        (void)queue_sensor(4 + k);
        (void)drain();
    }
    FJ_CHECK_EQ_INT(port.stats.sync_missed, 2);
    for (uint32_t m = 2U; m < limit; m++) {
        FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_ENABLED);
        fake.now = port.sync_deadline;
        FJ_CHECK(fj_linux_sync_timer(&port, true, fake.now));
    }
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_FAULT);
    FJ_CHECK(fj_drive_errors(&drive) == FJ_PROTO_FAULT_SYNC_TIMEOUT);
    FJ_CHECK_EQ_INT(port.stats.sync_missed, limit);
    FJ_CHECK_EQ_INT(port.stats.sync_silences, limit - 2U);
    char want[96];
    (void)snprintf(want, sizeof want, "\"sync_missed\": %u, \"sync_missed_max\": %u, \"sync_silences\": %u",
                   (unsigned)limit, (unsigned)limit, (unsigned)(limit - 2U));
    check_stats_say(want);
}

/* The loop's system calls in the statistics: the total its I/O counted, and per tick; the lockstep
 * loop's wake-ups. */
static void test_the_stats_count_the_system_calls(void)
{
    start(true);
    enable_and_run(); /* three ticks */
    port.stats.syscalls = 10U;
    port.stats.wakeups = 4U;
    check_stats_say("\"syscalls\": {\"total\": 10, \"per_tick\": 3.333}, \"wakeups\": 4");
    start(true); /* no tick: no quotient */
    check_stats_say("\"syscalls\": {\"total\": 0, \"per_tick\": 0.000}, \"wakeups\": 0");
}

/* With a key: a host whose answers take 250 ms, longer than the first two waits (fj_drive_resync_wait_ms:
 * 100 ms, then 200 ms), still gets through. Each challenge arms a fresh nonce, so an answer to the one
 * before is refused (BAD_CHALLENGE): the answers to the challenges of 0 and 100 ms come at 250 and
 * 350 ms, after the next challenge; the third, sent at 300 ms with 400 ms to wait, is answered at
 * 550 ms. With a fixed 100 ms wait no answer would ever come in time. */
static void test_a_slow_host_gets_through_the_resync(void)
{
    start(false);
    static const uint8_t key[FJ_SIPHASH_KEY_BYTES] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};
    fj_drive_set_key(&drive, key);
    fj_secoc_tx_t host_tx;
    fj_secoc_tx_init(&host_tx, key, 0U);
    const uint64_t t0 = fake.now, rtt = 250000000ULL, step = 10000000ULL;
    struct canfd_frame answer[8];
    uint64_t due[8];
    unsigned int challenges = 0U, answers = 0U, delivered = 0U;
    uint64_t synced_at = 0U;
    while ((fake.now - t0) <= 3000000000ULL) {
        fake.queued = fake.next = 0U;
        if ((delivered < answers) && (fake.now >= due[delivered])) {
            queue_raw(&answer[delivered++]);
        }
        (void)fj_linux_drain(&port, false);
        if (!fj_drive_needs_resync(&drive)) {
            synced_at = fake.now - t0;
            break;
        }
        fake.n_sent = 0U;
        (void)fj_linux_resync(&port, fake.now);
        for (unsigned int i = 0U; i < fake.n_sent; i++) {
            const fj_can_frame_t *c = &fake.sent[i];
            if (((c->id & FJ_PROTO_CMD_MASK) != FJ_PROTO_CMD_DRIVE_RESYNC_REQUEST) || (answers >= 8U)) {
                continue;
            }
            challenges++;
            struct canfd_frame *a = &answer[answers];
            memset(a, 0, sizeof *a);
            a->can_id = FJ_PROTO_CAN_ID(NODE, FJ_PROTO_CMD_HOST_RESYNC);
            a->len = (uint8_t)FJ_PROTO_FD_LENGTH;
            a->flags = CANFD_FDF;
            FJ_CHECK(fj_secoc_tx_answer(&host_tx, (uint16_t)c->id, c->data, FJ_PROTO_DLC, &c->data[FJ_PROTO_DLC],
                                        (uint16_t)a->can_id, a->data, &a->data[FJ_PROTO_DLC]) == FJ_SECOC_OK);
            due[answers++] = fake.now + rtt;
        }
        fake.now += step;
    }
    FJ_CHECK_EQ_INT(challenges, 3); /* at 0, 100 and 300 ms */
    FJ_CHECK_EQ_INT(synced_at, 550000000ULL);
    FJ_CHECK_EQ_INT(fj_drive_auth_count(&drive, FJ_SECOC_BAD_CHALLENGE), 2); /* the answers to the first two */
    FJ_CHECK_EQ_INT(port.challenges, 3);
    FJ_CHECK(!fj_linux_resync(&port, fake.now) && (port.challenges == 0U)); /* answered: the shortest again */
}

/* The loop's wake-up at the fake's clock, the queue forgotten after it. */
static uint64_t lockstep(void)
{
    const uint64_t t = fj_linux_lockstep(&port, fake.now);
    fake.queued = 0U;
    fake.next = 0U;
    FJ_CHECK(fj_drive_invariants_hold(&drive));
    return t;
}

/* A period of the host's whose frames come together (Sensor, Sync) is three calls of the I/O: the
 * waiting read, the clock, the VoltageCmd's send; the tick's computation and latency are timed (two
 * more clock reads) in one period in FJ_LINUX_LOCKSTEP_SAMPLE; the period histogram has every one. */
static void test_a_lockstep_period_is_three_calls(void)
{
    start(true);
    enable_and_run(); /* three ticks: the first of them timed */
    const uint64_t ticks = port.stats.ticks, timed = port.stats.compute.count;
    FJ_CHECK_EQ_INT(timed, 1);
    (void)io_calls();
    unsigned int calls = 0U;
    const unsigned int periods = 2U * FJ_LINUX_LOCKSTEP_SAMPLE;
    for (unsigned int k = 0U; k < periods; k++) {
        fake.now += 500000U; /* the host's period */
        (void)queue_sensor(4 + (int32_t)k);
        queue_sync((uint16_t)(4U + k));
        const uint64_t woke = fake.now;
        const uint64_t t = lockstep();
        FJ_CHECK(t == woke); /* an untimed tick reads no clock: the wake-up's stamp */
        FJ_CHECK(fake.waiting_recvs == 1U && fake.recvs == 1U && fake.waits == 0U);
        FJ_CHECK(port.sync_deadline == t + FJ_LINUX_SYNC_SILENCE_NS);
        calls += io_calls();
    }
    FJ_CHECK_EQ_INT(port.stats.ticks, ticks + periods);
    FJ_CHECK_EQ_INT(port.stats.compute.count, timed + 2U); /* ticks 16 and 32 */
    FJ_CHECK_EQ_INT(port.stats.latency.count, timed + 2U);
    FJ_CHECK_EQ_INT(port.stats.period.count, ticks + periods - 1U);
    FJ_CHECK_EQ_INT(calls, 3U * periods + 2U * 2U);
    FJ_CHECK_EQ_INT(port.stats.wakeups, periods);
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_ENABLED);
    FJ_CHECK_EQ_INT(port.stats.sync_missed, 0);
}

/* A Sensor frame that wakes the loop alone is a period going on (the backstop re-armed), no tick; its
 * Sync, in the next wake-up, ticks with the Sensor frame's sample. */
static void test_a_sensor_frame_alone_waits_for_its_sync(void)
{
    start(true);
    enable_and_run();
    const uint64_t ticks = port.stats.ticks;
    fake.now += 5000000U;
    (void)queue_sensor(4);
    const uint64_t t = lockstep();
    FJ_CHECK_EQ_INT(port.stats.ticks, ticks);
    FJ_CHECK(port.sample_pending && port.sync_deadline == t + FJ_LINUX_SYNC_SILENCE_NS);
    queue_sync(4U);
    (void)lockstep();
    FJ_CHECK_EQ_INT(port.stats.ticks, ticks + 1U);
    FJ_CHECK(!port.sample_pending);
}

/* Silence: the waiting reads time out (FJ_LINUX_RECV_WAIT_NS, counting nothing) while at least
 * FJ_LINUX_RECV_WAIT_LEFT_NS are left, then one io.wait to the expiry itself: the missed Sync at
 * FJ_LINUX_SYNC_SILENCE_NS after the last period exactly, re-armed from there. */
static void test_the_backstop_expires_when_due(void)
{
    start(true);
    enable_and_run();
    (void)queue_sensor(4); /* the last period, through the loop: the backstop armed from it */
    queue_sync(4U);
    const uint64_t armed = lockstep() + FJ_LINUX_SYNC_SILENCE_NS;
    FJ_CHECK(port.sync_deadline == armed);
    (void)io_calls();
    uint64_t t = 0U;
    do {
        FJ_CHECK_EQ_INT(port.stats.sync_silences, 0);
        t = lockstep();
    } while (fake.waits == 0U);
    const unsigned int reads = fake.waiting_recvs;
    const unsigned int want_reads =
        (unsigned int)((FJ_LINUX_SYNC_SILENCE_NS - FJ_LINUX_RECV_WAIT_LEFT_NS) / FJ_LINUX_RECV_WAIT_NS) + 1U;
    FJ_CHECK_EQ_INT(reads, want_reads);
    FJ_CHECK(t == armed && fake.now == armed); /* the last stretch ended at the deadline */
    FJ_CHECK_EQ_INT(port.stats.sync_silences, 1);
    FJ_CHECK_EQ_INT(port.stats.sync_missed, 1);
    FJ_CHECK(port.sync_deadline == armed + FJ_LINUX_SYNC_SILENCE_NS);
    (void)queue_sensor(5); /* a frame in the last stretch: the wait sees it, the read takes it */
    fake.now = port.sync_deadline - FJ_LINUX_RECV_WAIT_LEFT_NS + 1U;
    (void)io_calls();
    t = lockstep();
    FJ_CHECK(fake.waits == 1U && fake.waited_ns == FJ_LINUX_RECV_WAIT_LEFT_NS - 1U && fake.recvs == 1U);
    FJ_CHECK(port.sync_deadline == t + FJ_LINUX_SYNC_SILENCE_NS);
    FJ_CHECK_EQ_INT(port.stats.sync_silences, 1);
}

/* A signal ends a waiting read at once (EINTR): nothing read, nothing counted, the clock read once;
 * the next wake-up waits again. Not ENABLED, the wait is FJ_LINUX_IDLE_WAIT_NS from now and ends
 * counting nothing. */
static void test_an_interrupted_wait_counts_nothing(void)
{
    start(true);
    enable_and_run();
    const uint64_t deadline = port.sync_deadline, before = fake.now, rx = port.stats.frames_rx;
    (void)io_calls();
    fake.interrupt = true;
    const uint64_t t = lockstep();
    FJ_CHECK(t == before && fake.waiting_recvs == 1U && fake.clocks == 1U);
    FJ_CHECK_EQ_INT(io_calls(), 2);
    FJ_CHECK(port.sync_deadline == deadline);
    FJ_CHECK_EQ_INT(port.stats.sync_missed, 0);
    FJ_CHECK_EQ_INT(port.stats.frames_rx, rx);
    start(true); /* DISABLED */
    const uint64_t t0 = fake.now;
    (void)lockstep();
    FJ_CHECK(port.sync_deadline == t0 + FJ_LINUX_IDLE_WAIT_NS);
    FJ_CHECK(fake.now == t0 + FJ_LINUX_RECV_WAIT_NS); /* a waiting read that timed out */
    FJ_CHECK_EQ_INT(port.stats.sync_missed, 0);
}

int main(void)
{
    FJ_RUN(test_the_default_limit_is_the_boards);
    FJ_RUN(test_sensor_frames_without_a_sync_are_missed_periods);
    FJ_RUN(test_a_batch_is_counted_in_its_order);
    FJ_RUN(test_a_sync_restarts_the_count);
    FJ_RUN(test_refused_frames_count_nothing);
    FJ_RUN(test_no_count_outside_lockstep);
    FJ_RUN(test_the_silence_backstop);
    FJ_RUN(test_nothing_counts_before_the_first_sync);
    FJ_RUN(test_periods_and_silences_add_up);
    FJ_RUN(test_the_stats_count_the_system_calls);
    FJ_RUN(test_a_slow_host_gets_through_the_resync);
    FJ_RUN(test_a_lockstep_period_is_three_calls);
    FJ_RUN(test_a_sensor_frame_alone_waits_for_its_sync);
    FJ_RUN(test_the_backstop_expires_when_due);
    FJ_RUN(test_an_interrupted_wait_counts_nothing);
    return FJ_TEST_END();
}
