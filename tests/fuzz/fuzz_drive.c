/* fuzz_drive: arbitrary frame sequences into the drive (fj_drive_receive) interleaved with control
 * periods (fj_drive_tick), polls and port events, with the drive's invariants asserted after every
 * call:
 * - fj_drive_invariants_hold() and fj_controller_invariants_hold() of its law;
 * - the node in the configuration (parameter drive.node, readable over the bus) is the node the
 *   drive receives and sends as;
 * - fj_drive_voltage() is finite, |u| <= controller.u_N, <= the board's supply (fj_drive_limits_t),
 *   <= the voltage limit a SensorAux frame measured and <= 24 V (what a VoltageCmd can carry), and
 *   exactly 0 unless the state is ENABLED; the configuration stays within the board's limits,
 *   whatever parameter was written;
 * - a tick returns at most cap frames, every one of them decodes, and (cap >= 1) the last one is the
 *   VoltageCmd, active exactly when ENABLED, carrying the drive's voltage to the millivolt;
 * - a frame for another node, or with a bad identifier, changes nothing but the rejection counters
 *   (command authority: state, errors, voltage, configuration and sensor data stay as they were);
 * - with a key (byte 0 bit 3), the secure receive path: the fuzzer's host secures its frames and keeps
 *   both directions synced (it answers the drive's challenges), every frame the drive sends but
 *   Telemetry is a 12-byte secured frame that verifies; a frame that does not verify (RAW, FORGED
 *   under another key, REPLAY of the last secured one) changes nothing but the counters, or latches
 *   exactly FJ_PROTO_FAULT_AUTH (AUTH_FAULT_COUNT bad MACs within the window).
 *
 * Input (every field is read as far as the input goes; missing bytes are 0):
 *   byte 0      base configuration: bit 0 = lab gains with nominal-gain scaling (else the paper's
 *               defaults), bit 1 = PID law, bit 2 = telemetry off, bit 3 = with a key (resynced at
 *               start), else insecure (fj_drive_allow_insecure)
 *   byte 1      n = number of parameter writes before fj_drive_init (n % 8), then n x (index u8,
 *               value f32); if fj_drive_init refuses the result, the base configuration is used
 *   then ops, each an opcode byte (% OP_COUNT) and its operands:
 *     RAW        id u32, dlc u8, data[12]             any frame, as received
 *     PROTECTED  cmd u8, dlc u8, data[1..7]           our node, E2E CRC and counter made valid
 *     STATE      request u8 (% 8), seq u8             a StateRequest, encoded (invalid requests
 *                                                     are sent as PROTECTED frames)
 *     SENSOR     link i32, motor i32, code u16        a Sensor frame (code % 4096)
 *     PARAM      op u8, type u8, index u16, value u32 a ParamRequest (int or float bits)
 *     REFERENCE  field u8, kind u8, value f32         a Reference frame
 *     TICK       cap u8 (% 6)                         one control period
 *     POLL       cap u8 (% 6)
 *     SYNC       step u16                             a Sync frame, then a tick with cap 4
 *     FAULT      bits u16                             fj_drive_fault (a port fault)
 *     TIMING     period, compute, latency, jitter u16, misses u32
 *     SHUTDOWN
 *     RUN        periods u8 (% 64), dlink i8, dmotor i8, code u16
 *                                                     lockstep periods (Sensor, Sync, tick) with
 *                                                     counts moving by dlink, dmotor per period
 *     SYNC_MISSED n u8 (% 16)                         n periods of the port's timer without a Sync
 *     FORGED     cmd u8, data[8]                      with a key: a frame secured under another key
 *     REPLAY                                          with a key: the last secured frame again
 *     CHALLENGE  nonce u32                            with a key: the drive challenges the host (answered) */
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "fj_drive.h"
#include "fj_lab_config.h"
#include "fj_e2e.h"
#include "fj_fuzz.h"
#include "fj_params.h"
#include "fj_secoc.h"

enum {
    OP_RAW,
    OP_PROTECTED,
    OP_STATE,
    OP_SENSOR,
    OP_PARAM,
    OP_REFERENCE,
    OP_TICK,
    OP_POLL,
    OP_SYNC,
    OP_FAULT,
    OP_TIMING,
    OP_SHUTDOWN,
    OP_RUN,
    OP_SYNC_MISSED,
    OP_FORGED,
    OP_REPLAY,
    OP_CHALLENGE,
    OP_COUNT
};

#define VOLTAGE_FRAME_MAX 24.0F /* VoltageCmd.voltage range, protocol/flexjoint.dbc */
#define OUT_SLOTS         6U

static fj_drive_t drive;
static fj_drive_limits_t limits; /* fj_drive_limits_default: a 12 V board */
static fj_proto_tx_t host;       /* our side of the bus: host and plant, with valid E2E counters */
static fj_proto_rx_t monitor;
/* With a key: the host's freshness towards the drive, the drive's as the host checks it, another key's. */
static const uint8_t KEY[FJ_SIPHASH_KEY_BYTES] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};
static const uint8_t OTHER_KEY[FJ_SIPHASH_KEY_BYTES] = {16, 15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1};
static bool keyed;
static fj_secoc_tx_t host_tx;
static fj_secoc_tx_t foreign_tx;
static fj_secoc_rx_t host_rx;
static fj_can_frame_t last_secured; /* REPLAY sends it again */
static bool have_secured;

static void receive(const fj_can_frame_t *f);

/* With a key: what the drive sent, as the host reads it: its challenges answered, the rest verified. */
static void host_reads(fj_can_frame_t *out, size_t n)
{
    for (size_t i = 0U; i < n; i++) {
        fj_can_frame_t *f = &out[i];
        const uint32_t cmd = f->id & FJ_PROTO_CMD_MASK;
        if (cmd == FJ_PROTO_CMD_DRIVE_RESYNC_REQUEST) {
            FJ_FUZZ_CHECK(f->dlc == FJ_PROTO_FD_LENGTH);
            fj_can_frame_t answer;
            memset(&answer, 0, sizeof answer);
            answer.id = FJ_PROTO_CAN_ID(drive.rx.node, FJ_PROTO_CMD_HOST_RESYNC);
            answer.dlc = (uint8_t)FJ_PROTO_FD_LENGTH;
            FJ_FUZZ_CHECK(fj_secoc_tx_answer(&host_tx, (uint16_t)f->id, f->data, FJ_PROTO_DLC, &f->data[FJ_PROTO_DLC],
                                             (uint16_t)answer.id, answer.data,
                                             &answer.data[FJ_PROTO_DLC]) == FJ_SECOC_OK);
            receive(&answer);
            FJ_FUZZ_CHECK(!fj_drive_needs_resync(&drive));
            f->dlc = 0U; /* handled: not a codec frame */
        } else if (cmd == FJ_PROTO_CMD_DRIVE_RESYNC) {
            FJ_FUZZ_CHECK(fj_secoc_rx_resync(&host_rx, (uint16_t)f->id, f->data, FJ_PROTO_DLC,
                                             &f->data[FJ_PROTO_DLC]) == FJ_SECOC_OK);
            f->dlc = 0U;
        } else if (cmd != (uint32_t)FJ_CMD_TELEMETRY) {
            FJ_FUZZ_CHECK(f->dlc == FJ_PROTO_FD_LENGTH);
            const bool synced = host_rx.synced; /* before our resync (the boot Heartbeat): NOT_SYNCED */
            const fj_secoc_status_t st =
                fj_secoc_verify(&host_rx, (uint16_t)f->id, f->data, FJ_PROTO_DLC, &f->data[FJ_PROTO_DLC]);
            FJ_FUZZ_CHECK(st == (synced ? FJ_SECOC_OK : FJ_SECOC_NOT_SYNCED));
            f->dlc = (uint8_t)FJ_PROTO_DLC; /* its payload, for the codec */
        }
    }
}

/* With a key, one of our frames secured (its trailer, 12 bytes); remembered for REPLAY. */
static void secure(fj_can_frame_t *f, fj_secoc_tx_t *tx)
{
    if (keyed &&
        (fj_secoc_protect(tx, (uint16_t)f->id, f->data, FJ_PROTO_DLC, &f->data[FJ_PROTO_DLC]) == FJ_SECOC_OK)) {
        f->dlc = (uint8_t)FJ_PROTO_FD_LENGTH;
        if (tx == &host_tx) {
            last_secured = *f;
            have_secured = true;
        }
    }
}

static void base_config(fj_drive_config_t *cfg, uint8_t flags)
{
    fj_drive_config_default(cfg);
    if ((flags & 1U) != 0U) { /* the lab scenario's drive settings (tests/c/fj_lab_config.h) */
        fj_apply_lab_drive_config(cfg);
    }
    if ((flags & 2U) != 0U) {
        cfg->core.law = (uint32_t)FJ_LAW_PID;
    }
    if ((flags & 4U) != 0U) {
        cfg->drive.telemetry_divider = 0U;
    }
}

static void check_voltage(void)
{
    FJ_FUZZ_CHECK(fj_drive_invariants_hold(&drive));
    FJ_FUZZ_CHECK(fj_controller_invariants_hold(&drive.loop.ctrl));
    /* The node the drive reports (parameter drive.node) is the one it listens and sends as. */
    FJ_FUZZ_CHECK((drive.cfg.drive.node == drive.rx.node) && (drive.rx.node == drive.tx.node));
    const float u = fj_drive_voltage(&drive);
    FJ_FUZZ_CHECK(isfinite(u));
    FJ_FUZZ_CHECK(fabsf(u) <= drive.cfg.core.controller.u_N);
    FJ_FUZZ_CHECK(fabsf(u) <= VOLTAGE_FRAME_MAX);
    FJ_FUZZ_CHECK((fabsf(u) <= limits.supply_v) && (fabsf(u) <= fj_drive_voltage_limit(&drive)));
    FJ_FUZZ_CHECK(drive.cfg.core.controller.u_N <= limits.supply_v);
    FJ_FUZZ_CHECK(drive.cfg.drive.sensor_timeout_periods <= limits.max_sensor_timeout_periods);
    FJ_FUZZ_CHECK(drive.cfg.core.rate_hz <= limits.max_rate_hz);
    if (fj_drive_state(&drive) != FJ_STATE_ENABLED) {
        FJ_FUZZ_CHECK(fj_fuzz_is_zero(u));
    }
}

/* Every frame the drive sends decodes; a tick's burst ends with the VoltageCmd. */
static void check_sent(fj_can_frame_t *out, size_t n, size_t cap, bool is_tick)
{
    FJ_FUZZ_CHECK(n <= cap);
    if (keyed) {
        host_reads(out, n);
    } else {
        for (size_t i = 0U; i < n; i++) {
            FJ_FUZZ_CHECK(out[i].dlc == FJ_PROTO_DLC); /* insecure: classic frames only */
        }
    }
    for (size_t i = 0U; i < n; i++) {
        fj_proto_msg_t m;
        if (out[i].dlc == 0U) {
            continue; /* a resync frame, handled by host_reads */
        }
        FJ_FUZZ_CHECK(fj_proto_decode(&out[i], drive.tx.node, &m) == FJ_PROTO_OK);
        const bool last = (i + 1U == n);
        if (m.cmd == FJ_CMD_VOLTAGE_CMD) {
            FJ_FUZZ_CHECK(is_tick && last);
            FJ_FUZZ_CHECK(m.u.voltage_cmd.active == (fj_drive_state(&drive) == FJ_STATE_ENABLED));
            FJ_FUZZ_CHECK(fabsf(m.u.voltage_cmd.voltage - fj_drive_voltage(&drive)) <= 0.0006F);
            FJ_FUZZ_CHECK(fabsf(m.u.voltage_cmd.voltage) <= drive.cfg.core.controller.u_N + 0.0006F);
            if (!m.u.voltage_cmd.active) {
                FJ_FUZZ_CHECK(fj_fuzz_is_zero(m.u.voltage_cmd.voltage));
            }
        }
        if (is_tick && last && (cap >= 1U)) {
            FJ_FUZZ_CHECK(m.cmd == FJ_CMD_VOLTAGE_CMD);
        }
    }
    if (is_tick && (cap >= 1U)) {
        FJ_FUZZ_CHECK(n >= 1U);
    }
}

static void tick(size_t cap)
{
    fj_can_frame_t out[OUT_SLOTS];
    const fj_proto_state_t before = fj_drive_state(&drive);
    const size_t n = fj_drive_tick(&drive, out, cap);
    check_voltage();
    /* cap 0 leaves no room for the VoltageCmd: that is a CAN_TX fault, 0 V. */
    if ((cap == 0U) && (before != FJ_STATE_FAULT)) {
        FJ_FUZZ_CHECK(fj_drive_state(&drive) == FJ_STATE_FAULT);
    }
    check_sent(out, n, cap, true);
    for (size_t i = 0U; i < n; i++) {
        fj_proto_msg_t m;
        (void)fj_proto_receive(&monitor, &out[i], &m, NULL);
    }
}

static void poll(size_t cap)
{
    fj_can_frame_t out[OUT_SLOTS];
    const size_t n = fj_drive_poll(&drive, out, cap);
    check_voltage();
    check_sent(out, n, cap, false);
}

/* A frame that is not ours (bad identifier or another node) changes nothing that matters. */
static bool ours(const fj_can_frame_t *f)
{
    return (f->id <= FJ_PROTO_ID_MAX) && ((f->id >> FJ_PROTO_NODE_SHIFT) == drive.rx.node);
}

/* With a key, a frame that did not verify: nothing changed but the counters, or AUTH latched. */
static void check_refused(const fj_drive_t *before)
{
    FJ_FUZZ_CHECK(memcmp(&drive.cfg, &before->cfg, sizeof drive.cfg) == 0);
    FJ_FUZZ_CHECK(memcmp(&drive.sensor, &before->sensor, sizeof drive.sensor) == 0);
    FJ_FUZZ_CHECK(drive.sensor_new == before->sensor_new);
    FJ_FUZZ_CHECK(drive.sync_step == before->sync_step);
    FJ_FUZZ_CHECK(drive.seq_echo == before->seq_echo);
    if (fj_drive_state(&drive) != before->state) {
        FJ_FUZZ_CHECK(fj_drive_state(&drive) == FJ_STATE_FAULT);
        FJ_FUZZ_CHECK((uint16_t)(fj_drive_errors(&drive) & ~before->errors) == FJ_PROTO_FAULT_AUTH);
    }
}

static void receive(const fj_can_frame_t *f)
{
    const bool foreign = !ours(f);
    static fj_drive_t before;
    const bool track = foreign || keyed;
    if (track) {
        before = drive;
    }
    const fj_drive_rx_t rx = fj_drive_receive(&drive, f);
    check_voltage();
    if (keyed && (rx == 0U)) {
        check_refused(&before);
    }
    if (foreign) {
        FJ_FUZZ_CHECK(fj_drive_state(&drive) == before.state);
        FJ_FUZZ_CHECK(fj_drive_errors(&drive) == before.errors);
        FJ_FUZZ_CHECK(fj_fuzz_same_float(drive.voltage, before.voltage));
        FJ_FUZZ_CHECK(memcmp(&drive.cfg, &before.cfg, sizeof drive.cfg) == 0);
        FJ_FUZZ_CHECK(memcmp(&drive.sensor, &before.sensor, sizeof drive.sensor) == 0);
        FJ_FUZZ_CHECK(drive.sensor_new == before.sensor_new);
        FJ_FUZZ_CHECK(drive.heartbeat_due == before.heartbeat_due);
        FJ_FUZZ_CHECK(drive.response_pending == before.response_pending);
        FJ_FUZZ_CHECK(fj_drive_frames_rejected(&drive) == before.frames_rejected + 1U);
    }
}

static void send_msg(fj_proto_msg_t *m)
{
    fj_can_frame_t f;
    m->node = drive.rx.node;
    if (fj_proto_tx_encode(&host, m, &f) == FJ_PROTO_OK) {
        secure(&f, &host_tx);
        receive(&f);
    }
}

static void protected_frame(uint8_t cmd, uint8_t dlc, const uint8_t payload[7])
{
    fj_can_frame_t f;
    memset(&f, 0, sizeof f);
    f.id = FJ_PROTO_CAN_ID(drive.rx.node, cmd & FJ_PROTO_CMD_MASK);
    f.dlc = dlc;
    memcpy(&f.data[1], payload, 7U);
    const size_t c = (size_t)(cmd & FJ_PROTO_CMD_MASK);
    const uint8_t counter = (c < FJ_PROTO_CMD_COUNT) ? fj_e2e_tx_next(&host.tx[c]) : (uint8_t)(payload[0] & 0x0FU);
    fj_e2e_protect((uint16_t)f.id, counter, f.data, FJ_PROTO_DLC);
    if (dlc == FJ_PROTO_DLC) {
        secure(&f, &host_tx);
    }
    receive(&f);
}

static void sensor(int32_t link, int32_t motor, uint16_t code)
{
    fj_proto_msg_t m;
    memset(&m, 0, sizeof m);
    m.cmd = FJ_CMD_SENSOR;
    m.u.sensor.link_counts = link;
    m.u.sensor.motor_counts = motor;
    m.u.sensor.current_code = (uint16_t)(code % 4096U);
    send_msg(&m);
}

static void sync(uint16_t step)
{
    fj_proto_msg_t m;
    memset(&m, 0, sizeof m);
    m.cmd = FJ_CMD_SYNC;
    m.u.sync.step = step;
    m.u.sync.time_us = (uint32_t)step * 1000U;
    send_msg(&m);
}

static void init_drive(fj_fuzz_in_t *in)
{
    const uint8_t flags = fj_fuzz_u8(in);
    fj_drive_config_t cfg;
    base_config(&cfg, flags);
    const uint32_t writes = fj_fuzz_u8(in) % 8U;
    for (uint32_t i = 0U; i < writes; i++) {
        const uint32_t index = fj_fuzz_u8(in);
        const float value = fj_fuzz_f32(in);
        (void)fj_drive_param_set(&cfg, index, value);
    }
    uint32_t bad = 0U;
    fj_drive_limits_default(&limits);
    if (fj_drive_init(&drive, &cfg, &limits, &bad) != FJ_OK) {
        FJ_FUZZ_CHECK(bad < fj_drive_param_count());
        base_config(&cfg, flags);
        FJ_FUZZ_CHECK(fj_drive_init(&drive, &cfg, &limits, NULL) == FJ_OK);
    }
    fj_proto_tx_init(&host, (uint8_t)cfg.drive.node);
    fj_proto_rx_init(&monitor, (uint8_t)cfg.drive.node, 15U);
    keyed = (flags & 8U) != 0U;
    have_secured = false;
    fj_secoc_tx_init(&host_tx, KEY, 0U);
    fj_secoc_tx_init(&foreign_tx, OTHER_KEY, 0U);
    fj_secoc_rx_init(&host_rx, KEY, 8U);
    if (keyed) { /* both directions set up, as a host does before its first request */
        fj_drive_set_key(&drive, KEY);
        fj_drive_challenge(&drive, 0xC0FFEEU);
        poll(OUT_SLOTS);
        fj_can_frame_t ask;
        memset(&ask, 0, sizeof ask);
        ask.id = FJ_PROTO_CAN_ID(drive.rx.node, FJ_PROTO_CMD_HOST_RESYNC_REQUEST);
        ask.dlc = (uint8_t)FJ_PROTO_FD_LENGTH;
        fj_secoc_rx_challenge(&host_rx, 0xBEEFU, (uint16_t)ask.id, ask.data, &ask.data[FJ_PROTO_DLC]);
        receive(&ask);
        poll(OUT_SLOTS);
        FJ_FUZZ_CHECK(host_rx.synced && fj_drive_needs_resync(&drive)); /* it challenges a new session back */
        fj_drive_challenge(&drive, 0xC0FFEFU);
        poll(OUT_SLOTS);
        FJ_FUZZ_CHECK(!fj_drive_needs_resync(&drive));
    } else {
        fj_drive_allow_insecure(&drive);
    }
    check_voltage();
    FJ_FUZZ_CHECK(fj_drive_state(&drive) == FJ_STATE_DISABLED);
}

/* FJ_FUZZ_TRACE=1 in the environment: one line per op (to read a crash or a seed). */
static void trace(unsigned op)
{
    static int on = -1;
    if (on < 0) {
        on = (getenv("FJ_FUZZ_TRACE") != NULL) ? 1 : 0;
    }
    if (on != 0) {
        (void)fprintf(stderr, "op %2u: state %d errors 0x%04x u %+.4f V rejected %u refused %u\n", op,
                      (int)fj_drive_state(&drive), (unsigned)fj_drive_errors(&drive), (double)fj_drive_voltage(&drive),
                      (unsigned)fj_drive_frames_rejected(&drive), (unsigned)fj_drive_requests_refused(&drive));
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fj_fuzz_in_t in = {data, size, 0U};
    init_drive(&in);
    int32_t link = 0;
    int32_t motor = 0;
    uint16_t step = 0U;
    while (fj_fuzz_more(&in)) {
        fj_proto_msg_t m;
        memset(&m, 0, sizeof m);
        const unsigned op = fj_fuzz_u8(&in) % OP_COUNT;
        switch (op) {
        case OP_RAW: {
            fj_can_frame_t f;
            f.id = fj_fuzz_u32(&in);
            f.dlc = fj_fuzz_u8(&in);
            for (size_t i = 0U; i < sizeof f.data; i++) {
                f.data[i] = fj_fuzz_u8(&in);
            }
            receive(&f);
            break;
        }
        case OP_PROTECTED: {
            const uint8_t cmd = fj_fuzz_u8(&in);
            const uint8_t dlc = fj_fuzz_u8(&in);
            uint8_t payload[7];
            for (size_t i = 0U; i < sizeof payload; i++) {
                payload[i] = fj_fuzz_u8(&in);
            }
            protected_frame(cmd, dlc, payload);
            break;
        }
        case OP_STATE:
            m.cmd = FJ_CMD_STATE_REQUEST;
            m.u.state_request.request = (uint8_t)(fj_fuzz_u8(&in) % 8U);
            m.u.state_request.seq = fj_fuzz_u8(&in);
            send_msg(&m); /* requests 5 .. 7 do not encode: nothing is sent */
            break;
        case OP_SENSOR: {
            link = fj_fuzz_i32(&in);
            motor = fj_fuzz_i32(&in);
            sensor(link, motor, fj_fuzz_u16(&in));
            break;
        }
        case OP_PARAM: {
            m.cmd = FJ_CMD_PARAM_REQUEST;
            m.u.param_request.op = (uint8_t)(fj_fuzz_u8(&in) & 1U);
            m.u.param_request.value_type = (uint8_t)(fj_fuzz_u8(&in) & 1U);
            m.u.param_request.index = fj_fuzz_u16(&in);
            const uint32_t bits = fj_fuzz_u32(&in);
            memcpy(&m.u.param_request.value_float, &bits, sizeof bits);
            memcpy(&m.u.param_request.value_int, &bits, sizeof bits);
            send_msg(&m); /* a non-finite float does not encode (the wire cannot carry it) */
            break;
        }
        case OP_REFERENCE: {
            m.cmd = FJ_CMD_REFERENCE;
            m.u.reference.field = (uint8_t)(fj_fuzz_u8(&in) % 6U);
            m.u.reference.kind = (uint8_t)(fj_fuzz_u8(&in) & 1U);
            const float v = fj_fuzz_f32(&in);
            m.u.reference.amplitude = v;
            m.u.reference.omega = v;
            m.u.reference.phase = v;
            m.u.reference.offset = v;
            m.u.reference.blend_s = v;
            send_msg(&m);
            break;
        }
        case OP_TICK:
            tick(fj_fuzz_u8(&in) % OUT_SLOTS);
            break;
        case OP_POLL:
            poll(fj_fuzz_u8(&in) % OUT_SLOTS);
            break;
        case OP_SYNC:
            step = fj_fuzz_u16(&in);
            sync(step);
            tick(FJ_DRIVE_MAX_TX);
            break;
        case OP_FAULT: {
            const uint16_t bits = fj_fuzz_u16(&in);
            fj_drive_fault(&drive, bits);
            check_voltage();
            if (bits != 0U) {
                FJ_FUZZ_CHECK(fj_drive_state(&drive) == FJ_STATE_FAULT);
            }
            break;
        }
        case OP_TIMING: {
            fj_drive_timing_t t;
            t.period_us = fj_fuzz_u16(&in);
            t.compute_us = fj_fuzz_u16(&in);
            t.latency_us = fj_fuzz_u16(&in);
            t.jitter_us = fj_fuzz_u16(&in);
            t.deadline_misses = fj_fuzz_u32(&in);
            fj_drive_set_timing(&drive, &t);
            check_voltage();
            break;
        }
        case OP_SHUTDOWN:
            fj_drive_shutdown(&drive);
            check_voltage();
            FJ_FUZZ_CHECK((fj_drive_state(&drive) == FJ_STATE_DISABLED) || (fj_drive_state(&drive) == FJ_STATE_FAULT));
            break;
        case OP_RUN: {
            const uint32_t periods = fj_fuzz_u8(&in) % 64U;
            const int8_t dl = (int8_t)fj_fuzz_u8(&in);
            const int8_t dm = (int8_t)fj_fuzz_u8(&in);
            const uint16_t code = fj_fuzz_u16(&in);
            for (uint32_t k = 0U; k < periods; k++) {
                link = (int32_t)((uint32_t)link + (uint32_t)(int32_t)dl);
                motor = (int32_t)((uint32_t)motor + (uint32_t)(int32_t)dm);
                sensor(link, motor, code);
                step++;
                sync(step);
                tick(FJ_DRIVE_MAX_TX);
            }
            break;
        }
        case OP_SYNC_MISSED: {
            const uint32_t n = fj_fuzz_u8(&in) % 16U;
            for (uint32_t k = 0U; k < n; k++) {
                const bool faulted = fj_drive_sync_missed(&drive);
                FJ_FUZZ_CHECK(faulted == (fj_drive_state(&drive) == FJ_STATE_FAULT));
                check_voltage();
            }
            break;
        }
        case OP_FORGED: {
            fj_can_frame_t f;
            memset(&f, 0, sizeof f);
            f.id = FJ_PROTO_CAN_ID(drive.rx.node, fj_fuzz_u8(&in) & FJ_PROTO_CMD_MASK);
            f.dlc = (uint8_t)FJ_PROTO_DLC;
            for (size_t i = 0U; i < FJ_PROTO_DLC; i++) {
                f.data[i] = fj_fuzz_u8(&in);
            }
            foreign_tx.last = host_tx.last; /* at the freshness the drive expects next */
            secure(&f, &foreign_tx);
            receive(&f);
            break;
        }
        case OP_REPLAY:
            if (have_secured) {
                receive(&last_secured);
            }
            break;
        case OP_CHALLENGE:
            fj_drive_challenge(&drive, fj_fuzz_u32(&in));
            poll(OUT_SLOTS); /* the host answers it */
            break;
        default:
            break;
        }
        trace(op);
    }
    /* NULL arguments are ignored, never dereferenced. */
    fj_drive_receive(NULL, NULL);
    fj_drive_receive(&drive, NULL);
    FJ_FUZZ_CHECK(fj_drive_tick(NULL, NULL, 0U) == 0U);
    FJ_FUZZ_CHECK(!fj_drive_invariants_hold(NULL));
    FJ_FUZZ_CHECK(fj_fuzz_is_zero(fj_drive_voltage(NULL)));
    check_voltage();
    return 0;
}
