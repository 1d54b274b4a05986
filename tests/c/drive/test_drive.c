/* Black-box tests of fj_drive: everything goes in and out as CAN frames, as on the bus.
 *
 * Branches of fj_drive.c not taken, and why they cannot be reached through the API:
 * - the implicit defaults of switches over fj_proto_request_t, fj_proto_ref_field_t,
 *   fj_proto_cmd_t and fj_proto_telem_page_t: the decoder rejects values outside the enumerations,
 *   and telemetry pages never leave 0..10;
 * - param_status() for NULL / UNSTABLE / NUMERIC / NOT_READY / NOT_FINITE: fj_drive_param_set returns
 *   none of them for a decoded frame (the decoder rejects non-finite floats);
 * - the reference commit's validation failure: the DBC ranges of Reference fields lie inside the
 *   parameter table's ranges;
 * - an encode failure of a message the drive built itself (all fields in range by construction),
 *   and a full transmit buffer for the ParamResponse (the test harness always gives room for it);
 * - FJ_ERR_NOT_FINITE from the loop: the drive feeds it only decoded, finite sensor data;
 * - the last-line guard on the loop's voltage (non-finite or beyond u_N with FJ_OK): fj_loop_step
 *   and both laws already return FJ_ERR_NUMERIC or a clamped voltage; the guard stays for safety. */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "fj_drive.h"
#include "fj_lab_config.h"
#include "fj_params.h"
#include "fj_test.h"

#define NODE 1U

/* The other side of the bus: a host (state requests, parameters, reference) and the plant. */
static fj_proto_tx_t host;
static fj_proto_tx_t plant;
static fj_proto_rx_t monitor; /* decodes what the drive sends */
static fj_drive_t drive;
static fj_drive_limits_t limits; /* the board's: fj_drive_limits_default (12 V), set in main */
static fj_can_frame_t sent[FJ_DRIVE_MAX_TX];
static size_t n_sent;

/* Exact equality of floats, bit for bit (0 V must be exactly 0 V; a held voltage exactly held). */
static bool same_float(float a, float b) { return memcmp(&a, &b, sizeof a) == 0; }

static fj_drive_config_t lab_config(void)
{
    fj_drive_config_t cfg;
    fj_drive_config_default(&cfg);
    fj_apply_lab_drive_config(&cfg);
    return cfg;
}

static void start(const fj_drive_config_t *cfg)
{
    FJ_CHECK(fj_drive_init(&drive, cfg, &limits, NULL) == FJ_OK);
    fj_drive_allow_insecure(&drive); /* these tests are of the classic frames; test_drive_secoc.c has the key */
    fj_proto_tx_init(&host, NODE);
    fj_proto_tx_init(&plant, NODE);
    fj_proto_rx_init(&monitor, NODE, 15U);
}

static void send(fj_proto_tx_t *tx, fj_proto_msg_t *msg)
{
    fj_can_frame_t f;
    msg->node = (uint8_t)NODE;
    FJ_CHECK(fj_proto_tx_encode(tx, msg, &f) == FJ_PROTO_OK);
    fj_drive_receive(&drive, &f);
    FJ_CHECK(fj_drive_invariants_hold(&drive));
}

static fj_can_frame_t request_frame(fj_proto_request_t req, uint8_t seq)
{
    fj_proto_msg_t m;
    memset(&m, 0, sizeof m);
    m.node = (uint8_t)NODE;
    m.cmd = FJ_CMD_STATE_REQUEST;
    m.u.state_request.request = (uint8_t)req;
    m.u.state_request.seq = seq;
    fj_can_frame_t f;
    FJ_CHECK(fj_proto_tx_encode(&host, &m, &f) == FJ_PROTO_OK);
    return f;
}

static void request(fj_proto_request_t req, uint8_t seq)
{
    const fj_can_frame_t f = request_frame(req, seq);
    fj_drive_receive(&drive, &f);
    FJ_CHECK(fj_drive_invariants_hold(&drive));
}

static void sensor(int32_t link, int32_t motor, uint16_t code)
{
    fj_proto_msg_t m;
    memset(&m, 0, sizeof m);
    m.cmd = FJ_CMD_SENSOR;
    m.u.sensor.link_counts = link;
    m.u.sensor.motor_counts = motor;
    m.u.sensor.current_code = code;
    send(&plant, &m);
}

static void tick(void)
{
    n_sent = fj_drive_tick(&drive, sent, FJ_DRIVE_MAX_TX);
    FJ_CHECK(fj_drive_invariants_hold(&drive));
}

/* The last frame of a tick, decoded, must be the VoltageCmd (it closes the period's burst). */
static fj_proto_voltage_cmd_t last_voltage_cmd(void)
{
    fj_proto_msg_t m;
    memset(&m, 0, sizeof m);
    FJ_CHECK(n_sent >= 1U);
    FJ_CHECK(fj_proto_decode(&sent[(n_sent >= 1U) ? (n_sent - 1U) : 0U], (uint8_t)NODE, &m) == FJ_PROTO_OK);
    FJ_CHECK(m.cmd == FJ_CMD_VOLTAGE_CMD);
    return m.u.voltage_cmd;
}

static bool find_sent(fj_proto_cmd_t cmd, fj_proto_msg_t *out)
{
    for (size_t i = 0U; i < n_sent; i++) {
        if ((fj_proto_decode(&sent[i], (uint8_t)NODE, out) == FJ_PROTO_OK) && (out->cmd == cmd)) {
            return true;
        }
    }
    return false;
}

static void enable(void)
{
    request(FJ_REQ_READY, 1U);
    request(FJ_REQ_ENABLE, 2U);
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_ENABLED);
}

/* A lab arm held at an angle away from the sine's start: the law must push. */
static void run_enabled(int periods)
{
    for (int k = 0; k < periods; k++) {
        sensor(20, 0, 2048U);
        tick();
    }
}

static void test_init_rejects_an_invalid_configuration(void)
{
    fj_drive_config_t cfg = lab_config();
    cfg.core.rate_hz = 20.0F; /* c3 Ts = 3.2: the Euler updates would be unstable */
    uint32_t bad = 0U;
    FJ_CHECK(fj_drive_init(&drive, &cfg, &limits, &bad) == FJ_ERR_UNSTABLE);
    FJ_CHECK(strcmp(fj_drive_param_info(bad)->name, "controller.c3") == 0);
    FJ_CHECK(fj_drive_init(NULL, &cfg, &limits, NULL) == FJ_ERR_NULL);
    FJ_CHECK(!fj_drive_invariants_hold(NULL));
    FJ_CHECK(same_float(fj_drive_voltage(NULL), 0.0F));
}

static void test_starts_disabled_and_announces_itself(void)
{
    const fj_drive_config_t cfg = lab_config();
    start(&cfg);
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_DISABLED);
    tick();
    fj_proto_msg_t hb;
    FJ_CHECK(find_sent(FJ_CMD_HEARTBEAT, &hb));
    FJ_CHECK(hb.u.heartbeat.state == (uint8_t)FJ_STATE_DISABLED);
    FJ_CHECK(hb.u.heartbeat.errors == 0U);
    const fj_proto_voltage_cmd_t vc = last_voltage_cmd();
    FJ_CHECK(!vc.active);
    FJ_CHECK(same_float(vc.voltage, 0.0F));
}

static void test_normal_transitions(void)
{
    const fj_drive_config_t cfg = lab_config();
    start(&cfg);
    request(FJ_REQ_READY, 1U);
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_READY);
    request(FJ_REQ_READY, 2U); /* already there: no change */
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_READY);
    request(FJ_REQ_ENABLE, 3U);
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_ENABLED);
    request(FJ_REQ_ENABLE, 4U);
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_ENABLED);
    run_enabled(50);
    FJ_CHECK(fabsf(fj_drive_voltage(&drive)) > 0.1F);
    request(FJ_REQ_READY, 5U); /* ENABLED -> READY stops the motor */
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_READY);
    FJ_CHECK(same_float(fj_drive_voltage(&drive), 0.0F));
    request(FJ_REQ_ENABLE, 6U);
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_ENABLED);
    FJ_CHECK(drive.loop.k == 0U); /* every enable starts a fresh loop */
    request(FJ_REQ_DISABLE, 7U);
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_DISABLED);
    request(FJ_REQ_DISABLE, 8U);
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_DISABLED);
    request(FJ_REQ_NONE, 9U);
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_DISABLED);
    request(FJ_REQ_FAULT_RESET, 10U); /* not in FAULT: nothing to reset */
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_DISABLED);
    FJ_CHECK(fj_drive_requests_refused(&drive) == 0U);
    FJ_CHECK(drive.seq_echo == 10U);
    request(FJ_REQ_READY, 11U);
    request(FJ_REQ_DISABLE, 12U); /* READY -> DISABLED */
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_DISABLED);
}

static void test_enable_only_from_ready(void)
{
    const fj_drive_config_t cfg = lab_config();
    start(&cfg);
    request(FJ_REQ_ENABLE, 1U);
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_DISABLED);
    FJ_CHECK(fj_drive_requests_refused(&drive) == 1U);
    FJ_CHECK(drive.seq_echo == 1U); /* processed, refused: the Heartbeat tells the host */
}

static void enter_fault_by_watchdog(void)
{
    enable();
    run_enabled(5);
    for (uint32_t k = 0U; k < drive.cfg.drive.sensor_timeout_periods; k++) {
        tick();
    }
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_FAULT);
}

static void test_fault_is_latched_and_left_only_by_reset(void)
{
    const fj_drive_config_t cfg = lab_config();
    start(&cfg);
    enter_fault_by_watchdog();
    request(FJ_REQ_ENABLE, 10U);
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_FAULT); /* never FAULT -> ENABLED */
    request(FJ_REQ_READY, 11U);
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_FAULT);
    request(FJ_REQ_DISABLE, 12U);
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_FAULT);
    FJ_CHECK(fj_drive_requests_refused(&drive) == 3U);
    sensor(0, 0, 2048U); /* sensors come back: still latched */
    tick();
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_FAULT);
    FJ_CHECK((fj_drive_errors(&drive) & FJ_PROTO_FAULT_SENSOR_TIMEOUT) != 0U);
    const fj_can_frame_t reset = request_frame(FJ_REQ_FAULT_RESET, 13U);
    fj_drive_receive(&drive, &reset);
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_DISABLED); /* reset leads to DISABLED, not back to ENABLED */
    FJ_CHECK(fj_drive_errors(&drive) == 0U);
    /* Edge-triggered: the same frame again (same alive counter) is a repetition, not a new reset. */
    enter_fault_by_watchdog();
    const uint32_t rejected = fj_drive_frames_rejected(&drive);
    fj_drive_receive(&drive, &reset);
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_FAULT);
    FJ_CHECK(fj_drive_frames_rejected(&drive) == rejected + 1U);
}

static void test_watchdog_faults_with_zero_volts_in_time(void)
{
    fj_drive_config_t cfg = lab_config();
    cfg.drive.sensor_timeout_periods = 3U;
    start(&cfg);
    enable();
    run_enabled(30);
    const float held = fj_drive_voltage(&drive);
    FJ_CHECK(fabsf(held) > 0.0F);
    tick(); /* 1 and 2 periods without data: the last voltage is held */
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_ENABLED);
    FJ_CHECK(same_float(fj_drive_voltage(&drive), held));
    tick();
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_ENABLED);
    tick(); /* the third: FAULT, 0 V, in this very period's VoltageCmd */
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_FAULT);
    FJ_CHECK(fj_drive_errors(&drive) == FJ_PROTO_FAULT_SENSOR_TIMEOUT);
    const fj_proto_voltage_cmd_t vc = last_voltage_cmd();
    FJ_CHECK(!vc.active);
    FJ_CHECK(same_float(vc.voltage, 0.0F));
    fj_proto_msg_t hb;
    FJ_CHECK(find_sent(FJ_CMD_HEARTBEAT, &hb)); /* a state change is announced at once */
    FJ_CHECK(hb.u.heartbeat.state == (uint8_t)FJ_STATE_FAULT);
    FJ_CHECK(hb.u.heartbeat.errors == FJ_PROTO_FAULT_SENSOR_TIMEOUT);
}

static void test_corrupted_sensor_frames_count_as_no_data(void)
{
    fj_drive_config_t cfg = lab_config();
    cfg.drive.sensor_timeout_periods = 2U;
    start(&cfg);
    enable();
    run_enabled(10);
    const float held = fj_drive_voltage(&drive);
    for (int k = 0; k < 2; k++) {
        fj_proto_msg_t m;
        memset(&m, 0, sizeof m);
        m.node = (uint8_t)NODE;
        m.cmd = FJ_CMD_SENSOR;
        m.u.sensor.current_code = 4000U;
        fj_can_frame_t f;
        FJ_CHECK(fj_proto_tx_encode(&plant, &m, &f) == FJ_PROTO_OK);
        f.data[3] ^= 0x10U; /* one bit flipped on the wire */
        fj_drive_receive(&drive, &f);
        FJ_CHECK(same_float(fj_drive_voltage(&drive), held)); /* nothing changed */
        tick();
    }
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_FAULT);
    FJ_CHECK(fj_drive_errors(&drive) == (FJ_PROTO_FAULT_SENSOR_TIMEOUT | FJ_PROTO_FAULT_SENSOR_E2E));
    FJ_CHECK(drive.rx.e2e_wrong_crc == 2U);
}

static void test_malformed_frames_are_counted_and_change_nothing(void)
{
    const fj_drive_config_t cfg = lab_config();
    start(&cfg);
    enable();
    run_enabled(10);
    const float u = fj_drive_voltage(&drive);
    const fj_can_frame_t good = request_frame(FJ_REQ_DISABLE, 99U);
    fj_can_frame_t bad[6];
    for (size_t i = 0U; i < 6U; i++) {
        bad[i] = good;
    }
    bad[0].dlc = 7U;                                       /* wrong DLC */
    bad[1].id = FJ_PROTO_CAN_ID(2U, FJ_CMD_STATE_REQUEST); /* another node's frame */
    bad[2].id = FJ_PROTO_CAN_ID(NODE, 17U);                /* unknown command */
    bad[3].data[0] ^= 0xFFU;                               /* wrong CRC */
    bad[4].id |= 0x80000000U;                              /* extended-frame flag */
    bad[5].id = FJ_PROTO_CAN_ID(NODE, FJ_CMD_VOLTAGE_CMD); /* our own command, from someone else */
    for (size_t i = 0U; i < 6U; i++) {
        FJ_CHECK(fj_drive_receive(&drive, &bad[i]) == 0U);
        FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_ENABLED);
        FJ_CHECK(same_float(fj_drive_voltage(&drive), u));
        FJ_CHECK(fj_drive_invariants_hold(&drive));
    }
    FJ_CHECK(fj_drive_frames_rejected(&drive) == 6U);
    fj_drive_receive(&drive, NULL);
    FJ_CHECK(fj_drive_tick(&drive, NULL, 4U) == 0U);
    FJ_CHECK(fj_drive_tick(NULL, sent, 4U) == 0U);
    FJ_CHECK(fj_drive_receive(&drive, &good) != 0U); /* the intact frame still works afterwards */
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_DISABLED);
}

static fj_proto_param_response_t param(fj_proto_param_op_t op, const char *name, uint16_t raw_index,
                                       fj_proto_value_type_t type, float f, int32_t i)
{
    uint32_t index = raw_index;
    if (name != NULL) {
        FJ_CHECK(fj_drive_param_find(name, &index) == FJ_OK);
    }
    fj_proto_msg_t m;
    memset(&m, 0, sizeof m);
    m.cmd = FJ_CMD_PARAM_REQUEST;
    m.u.param_request.op = (uint8_t)op;
    m.u.param_request.index = (uint16_t)index;
    m.u.param_request.value_type = (uint8_t)type;
    m.u.param_request.value_float = f;
    m.u.param_request.value_int = i;
    send(&host, &m);
    tick();
    fj_proto_msg_t r;
    memset(&r, 0, sizeof r);
    FJ_CHECK(find_sent(FJ_CMD_PARAM_RESPONSE, &r));
    FJ_CHECK(r.u.param_response.index == (uint16_t)index);
    return r.u.param_response;
}

static void test_parameter_service(void)
{
    const fj_drive_config_t cfg = lab_config();
    start(&cfg);
    fj_proto_param_response_t r = param(FJ_PARAM_OP_READ, "controller.c1", 0U, FJ_PARAM_FLOAT32, 0.0F, 0);
    FJ_CHECK(r.value_type == (uint8_t)FJ_PARAM_FLOAT32);
    FJ_CHECK_NEAR(r.value_float, cfg.core.controller.c1, 0.0);
    r = param(FJ_PARAM_OP_READ, "sensors.encoder_cpr_link", 0U, FJ_PARAM_FLOAT32, 0.0F, 0);
    FJ_CHECK(r.value_type == (uint8_t)FJ_PARAM_INT32);
    FJ_CHECK(r.value_int == 4096);
    r = param(FJ_PARAM_OP_WRITE, "controller.c1", 0U, FJ_PARAM_FLOAT32, 40.0F, 0);
    FJ_CHECK(r.value_type == (uint8_t)FJ_PARAM_FLOAT32);
    FJ_CHECK_NEAR(drive.cfg.core.controller.c1, 40.0, 0.0);
    r = param(FJ_PARAM_OP_WRITE, "drive.telemetry_divider", 0U, FJ_PARAM_INT32, 0.0F, 8);
    FJ_CHECK(r.value_int == 8);
    FJ_CHECK(drive.cfg.drive.telemetry_divider == 8U);
    r = param(FJ_PARAM_OP_WRITE, "controller.c1", 0U, FJ_PARAM_FLOAT32, -1.0F, 0);
    FJ_CHECK(r.value_type == (uint8_t)FJ_PARAM_ERROR);
    FJ_CHECK(r.status == (uint8_t)FJ_PARAM_STATUS_OUT_OF_RANGE);
    r = param(FJ_PARAM_OP_WRITE, "drive.sensor_timeout_periods", 0U, FJ_PARAM_FLOAT32, 1.5F, 0);
    FJ_CHECK(r.status == (uint8_t)FJ_PARAM_STATUS_NOT_INTEGER);
    r = param(FJ_PARAM_OP_WRITE, "drive.node", 0U, FJ_PARAM_INT32, 0.0F, 5);
    FJ_CHECK(r.status == (uint8_t)FJ_PARAM_STATUS_READ_ONLY); /* fixed at fj_drive_init */
    FJ_CHECK(drive.cfg.drive.node == NODE);
    r = param(FJ_PARAM_OP_READ, NULL, 999U, FJ_PARAM_FLOAT32, 0.0F, 0);
    FJ_CHECK(r.status == (uint8_t)FJ_PARAM_STATUS_UNKNOWN_INDEX);
    enable();
    r = param(FJ_PARAM_OP_WRITE, "controller.c1", 0U, FJ_PARAM_FLOAT32, 50.0F, 0);
    FJ_CHECK(r.status == (uint8_t)FJ_PARAM_STATUS_REFUSED_STATE);
    FJ_CHECK_NEAR(drive.cfg.core.controller.c1, 40.0, 0.0);
    r = param(FJ_PARAM_OP_READ, "controller.c1", 0U, FJ_PARAM_FLOAT32, 0.0F, 0); /* reads still work */
    FJ_CHECK_NEAR(r.value_float, 40.0, 0.0);
}

static void test_invalid_combination_faults_at_ready_or_enable(void)
{
    const fj_drive_config_t cfg = lab_config();
    start(&cfg);
    /* Each value is in range, the combination is not: c2 Ts = 3 at 200 Hz. */
    (void)param(FJ_PARAM_OP_WRITE, "control.rate_hz", 0U, FJ_PARAM_FLOAT32, 200.0F, 0);
    request(FJ_REQ_READY, 1U);
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_FAULT);
    FJ_CHECK(fj_drive_errors(&drive) == FJ_PROTO_FAULT_CONFIG);
    request(FJ_REQ_FAULT_RESET, 2U);
    (void)param(FJ_PARAM_OP_WRITE, "control.rate_hz", 0U, FJ_PARAM_FLOAT32, 1000.0F, 0);
    request(FJ_REQ_READY, 3U);
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_READY);
    (void)param(FJ_PARAM_OP_WRITE, "control.rate_hz", 0U, FJ_PARAM_FLOAT32, 200.0F, 0); /* allowed in READY */
    request(FJ_REQ_ENABLE, 4U);
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_FAULT);
    FJ_CHECK(fj_drive_errors(&drive) == FJ_PROTO_FAULT_CONFIG);
}

static void test_sensor_data_the_config_cannot_read_faults(void)
{
    fj_drive_config_t cfg = lab_config();
    cfg.core.sensors.adc_bits = 10U; /* the plant sends 12-bit codes */
    start(&cfg);
    enable();
    sensor(0, 0, 2048U);
    tick();
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_FAULT);
    FJ_CHECK(fj_drive_errors(&drive) == FJ_PROTO_FAULT_CONFIG);
}

static void test_numeric_fault_latches(void)
{
    /* Every value is in range, but a drive that believes J1 = 1e-37 has g2 = 2e35 (and, with
     * Kt = 1e-30, a finite G): a turned motor shaft then drives the law's signals past FLT_MAX. */
    fj_drive_config_t cfg = lab_config();
    cfg.core.controller.variant = (uint32_t)FJ_VARIANT_PAPER;    /* the robust model and the observer */
    cfg.core.estimator.method = (uint32_t)FJ_EST_BACKWARD_EULER; /* would refuse such a plant */
    cfg.core.nominal.J1 = 1.0e-37F;
    cfg.core.nominal.Kt = 1.0e-30F;
    start(&cfg);
    enable();
    for (int k = 0; (k < 50) && (fj_drive_state(&drive) == FJ_STATE_ENABLED); k++) {
        sensor(0, ((k % 2) == 0) ? 250000 : -250000, 4000U);
        tick();
    }
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_FAULT);
    FJ_CHECK(fj_drive_errors(&drive) == FJ_PROTO_FAULT_NUMERIC);
    FJ_CHECK(drive.last_loop_status == FJ_ERR_NUMERIC);
    FJ_CHECK(same_float(fj_drive_voltage(&drive), 0.0F));
}

static void send_reference(fj_proto_ref_field_t field, float value, fj_proto_ref_kind_t kind)
{
    fj_proto_msg_t m;
    memset(&m, 0, sizeof m);
    m.cmd = FJ_CMD_REFERENCE;
    m.u.reference.field = (uint8_t)field;
    m.u.reference.kind = (uint8_t)kind;
    m.u.reference.amplitude = (field == FJ_REF_FIELD_AMPLITUDE) ? value : 0.0F;
    m.u.reference.omega = (field == FJ_REF_FIELD_OMEGA) ? value : 0.0F;
    m.u.reference.phase = (field == FJ_REF_FIELD_PHASE) ? value : 0.0F;
    m.u.reference.offset = (field == FJ_REF_FIELD_OFFSET) ? value : 0.0F;
    m.u.reference.blend_s = (field == FJ_REF_FIELD_BLEND) ? value : 0.0F;
    send(&host, &m);
}

static void test_reference_is_staged_then_committed(void)
{
    const fj_drive_config_t cfg = lab_config();
    start(&cfg);
    send_reference(FJ_REF_FIELD_AMPLITUDE, 0.5F, FJ_REF_KIND_SINE);
    send_reference(FJ_REF_FIELD_OMEGA, 2.0F, FJ_REF_KIND_SINE);
    send_reference(FJ_REF_FIELD_PHASE, 0.25F, FJ_REF_KIND_SINE);
    send_reference(FJ_REF_FIELD_OFFSET, 0.1F, FJ_REF_KIND_SINE);
    send_reference(FJ_REF_FIELD_BLEND, 1.0F, FJ_REF_KIND_SINE);
    FJ_CHECK_NEAR(drive.cfg.core.reference.amplitude, 1.0, 0.0); /* staged only */
    send_reference(FJ_REF_FIELD_COMMIT, 0.0F, FJ_REF_KIND_SINE);
    FJ_CHECK_NEAR(drive.cfg.core.reference.amplitude, 0.5, 0.0);
    FJ_CHECK_NEAR(drive.cfg.core.reference.omega, 2.0, 0.0);
    FJ_CHECK_NEAR(drive.cfg.core.reference.phase, 0.25, 0.0);
    FJ_CHECK_NEAR(drive.cfg.core.reference.offset, 0.1, 1e-7);
    FJ_CHECK_NEAR(drive.cfg.core.reference.blend_s, 1.0, 0.0);
    send_reference(FJ_REF_FIELD_COMMIT, 0.0F, FJ_REF_KIND_CONSTANT); /* hold the offset */
    FJ_CHECK_NEAR(drive.cfg.core.reference.amplitude, 0.0, 0.0);
    enable();
    send_reference(FJ_REF_FIELD_AMPLITUDE, 0.7F, FJ_REF_KIND_SINE);
    send_reference(FJ_REF_FIELD_COMMIT, 0.0F, FJ_REF_KIND_SINE);
    FJ_CHECK_NEAR(drive.cfg.core.reference.amplitude, 0.0, 0.0); /* not while moving */
    FJ_CHECK(fj_drive_requests_refused(&drive) == 1U);
}

/* A drive configured over CAN (fj-drive starts from its defaults): what it derives from its settings
 * follows the written ones. */
static void test_written_settings_take_effect(void)
{
    fj_drive_config_t cfg = lab_config();
    cfg.drive.heartbeat_hz = 10.0F; /* every 100 periods at 1 kHz */
    start(&cfg);
    FJ_CHECK(drive.heartbeat_divider == 100U);
    (void)param(FJ_PARAM_OP_WRITE, "control.rate_hz", 0U, FJ_PARAM_FLOAT32, 2000.0F, 0);
    FJ_CHECK(drive.heartbeat_divider == 200U); /* still 10 Heartbeats a second */
    (void)param(FJ_PARAM_OP_WRITE, "drive.heartbeat_hz", 0U, FJ_PARAM_FLOAT32, 20.0F, 0);
    FJ_CHECK(drive.heartbeat_divider == 100U);
    (void)param(FJ_PARAM_OP_READ, "drive.heartbeat_hz", 0U, FJ_PARAM_FLOAT32, 0.0F, 0);
    FJ_CHECK(drive.heartbeat_divider == 100U); /* a read changes nothing */
    /* reference.* written over CAN: a COMMIT of one staged field keeps the others as written */
    (void)param(FJ_PARAM_OP_WRITE, "reference.omega", 0U, FJ_PARAM_FLOAT32, 3.0F, 0);
    send_reference(FJ_REF_FIELD_AMPLITUDE, 0.5F, FJ_REF_KIND_SINE);
    send_reference(FJ_REF_FIELD_COMMIT, 0.0F, FJ_REF_KIND_SINE);
    FJ_CHECK_NEAR(drive.cfg.core.reference.omega, 3.0, 0.0);
    FJ_CHECK_NEAR(drive.cfg.core.reference.amplitude, 0.5, 0.0);
    /* a write of another parameter leaves the staged reference alone */
    send_reference(FJ_REF_FIELD_PHASE, 0.25F, FJ_REF_KIND_SINE);
    (void)param(FJ_PARAM_OP_WRITE, "controller.c1", 0U, FJ_PARAM_FLOAT32, 40.0F, 0);
    send_reference(FJ_REF_FIELD_COMMIT, 0.0F, FJ_REF_KIND_SINE);
    FJ_CHECK_NEAR(drive.cfg.core.reference.phase, 0.25, 0.0);
}

static void test_heartbeat_rate_and_telemetry(void)
{
    fj_drive_config_t cfg = lab_config();
    cfg.drive.heartbeat_hz = 10.0F; /* every 100 periods at 1 kHz */
    cfg.drive.telemetry_divider = 4U;
    start(&cfg);
    tick(); /* the announcement */
    int heartbeats = 0;
    for (int k = 0; k < 1000; k++) {
        tick();
        fj_proto_msg_t m;
        heartbeats += find_sent(FJ_CMD_HEARTBEAT, &m) ? 1 : 0;
        FJ_CHECK(!find_sent(FJ_CMD_TELEMETRY, &m)); /* none unless ENABLED */
    }
    FJ_CHECK(heartbeats == 10);
    enable();
    int telemetry = 0;
    for (int k = 0; k < 400; k++) {
        sensor(0, 0, 2048U);
        tick();
        fj_proto_msg_t m;
        if (find_sent(FJ_CMD_TELEMETRY, &m)) {
            telemetry++;
            FJ_CHECK(m.u.telemetry.page <= (uint8_t)FJ_TELEM_THETA5_NORM);
        }
    }
    FJ_CHECK(telemetry == 100);
}

static void test_random_frames_never_break_the_invariants(void)
{
    /* A bounded storm of arbitrary frames on our node, between valid sensor frames. */
    const fj_drive_config_t cfg = lab_config();
    start(&cfg);
    enable();
    uint32_t lcg = 12345U;
    for (int k = 0; k < 20000; k++) {
        fj_can_frame_t f;
        lcg = lcg * 1664525U + 1013904223U;
        f.id = FJ_PROTO_CAN_ID(NODE, (lcg >> 8) % 12U);
        f.dlc = (uint8_t)(((lcg >> 20) % 10U == 0U) ? (lcg >> 24) % 9U : 8U);
        for (size_t i = 0U; i < 8U; i++) {
            lcg = lcg * 1664525U + 1013904223U;
            f.data[i] = (uint8_t)(lcg >> 24);
        }
        fj_drive_receive(&drive, &f);
        if ((k % 4) == 0) {
            sensor(k % 3000, 70 * (k % 3000), 2048U);
            tick();
        }
        FJ_CHECK(fj_drive_invariants_hold(&drive));
        FJ_CHECK(fabsf(fj_drive_voltage(&drive)) <= cfg.core.controller.u_N);
    }
    FJ_CHECK(fj_drive_frames_rejected(&drive) > 15000U); /* almost all random frames fail their CRC */
}

static void test_voltage_limit_must_fit_the_frame(void)
{
    fj_drive_config_t cfg = lab_config();
    cfg.core.controller.u_N = 30.0F; /* a valid law, but VoltageCmd carries +/-24 V */
    fj_drive_limits_t wide = limits;
    wide.supply_v = 30.0F; /* no board may claim more than the frame carries */
    uint32_t bad = 0U;
    FJ_CHECK(fj_drive_init(&drive, &cfg, &wide, &bad) == FJ_ERR_RANGE);
    FJ_CHECK(bad == UINT32_MAX);
    wide.supply_v = 24.0F;
    FJ_CHECK(fj_drive_init(&drive, &cfg, &wide, &bad) == FJ_ERR_RANGE);
    FJ_CHECK(strcmp(fj_drive_param_info(bad)->name, "controller.u_N") == 0);
    FJ_CHECK(fj_drive_init(&drive, NULL, &limits, NULL) == FJ_ERR_NULL);
    FJ_CHECK(fj_drive_init(&drive, &cfg, NULL, NULL) == FJ_ERR_NULL);
}

/* The limits themselves: each one out of its range is refused (*bad_index UINT32_MAX). */
static void test_limits_are_checked(void)
{
    const fj_drive_config_t cfg = lab_config();
    fj_drive_limits_t l = limits;
    FJ_CHECK(fj_drive_init(&drive, &cfg, &l, NULL) == FJ_OK);
    const float supplies[] = {0.0F, -1.0F, NAN, 24.5F};
    for (size_t i = 0U; i < sizeof supplies / sizeof supplies[0]; i++) {
        l = limits;
        l.supply_v = supplies[i];
        FJ_CHECK(fj_drive_init(&drive, &cfg, &l, NULL) == FJ_ERR_RANGE);
    }
    const float rates[] = {0.0F, INFINITY, NAN};
    for (size_t i = 0U; i < sizeof rates / sizeof rates[0]; i++) {
        l = limits;
        l.max_rate_hz = rates[i];
        FJ_CHECK(fj_drive_init(&drive, &cfg, &l, NULL) == FJ_ERR_RANGE);
    }
    l = limits;
    l.max_sensor_timeout_periods = 0U;
    FJ_CHECK(fj_drive_init(&drive, &cfg, &l, NULL) == FJ_ERR_RANGE);
    l = limits;
    l.sync_timeout_periods = 0U;
    FJ_CHECK(fj_drive_init(&drive, &cfg, &l, NULL) == FJ_ERR_RANGE);
    fj_drive_limits_default(NULL); /* ignored */
    fj_drive_limits_default(&l);
    FJ_CHECK(same_float(l.supply_v, 12.0F) && (l.max_sensor_timeout_periods == 10U));
    FJ_CHECK((l.sync_timeout_periods == 5U) && same_float(l.max_rate_hz, 10000.0F));
}

/* Issue 14: what an attacker wrote while DISABLED (u_N 24 V on a 12 V supply, a 1000-period
 * sensor timeout, a rate beyond the board's) is refused, and the set stays as it was. */
static void test_no_write_lifts_a_limit(void)
{
    fj_drive_config_t cfg = lab_config();
    uint32_t bad = 0U;
    cfg.core.controller.u_N = 13.0F; /* above the 12 V supply */
    FJ_CHECK(fj_drive_init(&drive, &cfg, &limits, &bad) == FJ_ERR_RANGE);
    FJ_CHECK(strcmp(fj_drive_param_info(bad)->name, "controller.u_N") == 0);
    cfg = lab_config();
    cfg.drive.sensor_timeout_periods = 11U;
    FJ_CHECK(fj_drive_init(&drive, &cfg, &limits, &bad) == FJ_ERR_RANGE);
    FJ_CHECK(strcmp(fj_drive_param_info(bad)->name, "drive.sensor_timeout_periods") == 0);
    cfg = lab_config();
    cfg.core.rate_hz = 20000.0F;
    FJ_CHECK(fj_drive_init(&drive, &cfg, &limits, &bad) == FJ_ERR_RANGE);
    FJ_CHECK(strcmp(fj_drive_param_info(bad)->name, "control.rate_hz") == 0);
    cfg = lab_config();
    start(&cfg);
    const uint32_t refused = fj_drive_requests_refused(&drive);
    fj_proto_param_response_t r = param(FJ_PARAM_OP_WRITE, "controller.u_N", 0U, FJ_PARAM_FLOAT32, 24.0F, 0);
    FJ_CHECK((r.value_type == (uint8_t)FJ_PARAM_ERROR) && (r.status == (uint8_t)FJ_PARAM_STATUS_OUT_OF_RANGE));
    r = param(FJ_PARAM_OP_WRITE, "drive.sensor_timeout_periods", 0U, FJ_PARAM_INT32, 0.0F, 1000);
    FJ_CHECK(r.status == (uint8_t)FJ_PARAM_STATUS_OUT_OF_RANGE);
    r = param(FJ_PARAM_OP_WRITE, "control.rate_hz", 0U, FJ_PARAM_FLOAT32, 10001.0F, 0);
    FJ_CHECK(r.status == (uint8_t)FJ_PARAM_STATUS_OUT_OF_RANGE);
    FJ_CHECK(fj_drive_requests_refused(&drive) == refused + 3U);
    FJ_CHECK(same_float(drive.cfg.core.controller.u_N, cfg.core.controller.u_N));
    FJ_CHECK(drive.cfg.drive.sensor_timeout_periods == cfg.drive.sensor_timeout_periods);
    FJ_CHECK(same_float(drive.cfg.core.rate_hz, cfg.core.rate_hz));
    r = param(FJ_PARAM_OP_WRITE, "controller.u_N", 0U, FJ_PARAM_FLOAT32, 11.0F, 0); /* within: taken */
    FJ_CHECK((r.status == (uint8_t)FJ_PARAM_STATUS_OK) && same_float(r.value_float, 11.0F));
    r = param(FJ_PARAM_OP_WRITE, "drive.sensor_timeout_periods", 0U, FJ_PARAM_INT32, 0.0F, 10);
    FJ_CHECK((r.status == (uint8_t)FJ_PARAM_STATUS_OK) && (r.value_int == 10));
    request(FJ_REQ_READY, 1U);
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_READY);
}

static void sensor_aux(float bus_voltage)
{
    fj_proto_msg_t m;
    memset(&m, 0, sizeof m);
    m.cmd = FJ_CMD_SENSOR_AUX;
    m.u.sensor_aux.bus_voltage = bus_voltage;
    send(&plant, &m);
}

/* The applied limit follows the measured supply down, never above the board's; the law's own
 * voltage is clamped whatever its sign. */
static void test_bus_voltage_lowers_the_limit(void)
{
    const fj_drive_config_t cfg = lab_config();
    start(&cfg);
    FJ_CHECK(same_float(fj_drive_voltage_limit(&drive), 12.0F)); /* min(u_N 12, supply 12), none measured */
    FJ_CHECK(same_float(fj_drive_voltage_limit(NULL), 0.0F));
    sensor_aux(12.0F); /* the lab's supply as SensorAux carries it: no change */
    FJ_CHECK(same_float(fj_drive_voltage_limit(&drive), 12.0F));
    sensor_aux(11.9995F); /* within the frame's resolution of the limit: the limit */
    FJ_CHECK(same_float(fj_drive_voltage_limit(&drive), 12.0F));
    sensor_aux(30.0F); /* a higher supply never raises it */
    FJ_CHECK(same_float(fj_drive_voltage_limit(&drive), 12.0F));
    enable();
    bool positive = false;
    bool negative = false;
    for (int k = 0; (k < 400) && !(positive && negative); k++) {
        sensor((k < 200) ? 600 : -600, 0, 2048U);
        sensor_aux(12.0F);
        tick();
        const float law = drive.voltage;
        sensor_aux(0.25F);
        FJ_CHECK(fabsf(fj_drive_voltage_limit(&drive) - 0.25F) < 1e-6F);
        const float u = fj_drive_voltage(&drive);
        FJ_CHECK(fabsf(u) <= fj_drive_voltage_limit(&drive));
        if (law > 0.25F) {
            positive = true;
            FJ_CHECK(same_float(u, fj_drive_voltage_limit(&drive)));
        } else if (law < -0.25F) {
            negative = true;
            FJ_CHECK(same_float(u, -fj_drive_voltage_limit(&drive)));
        } else {
            FJ_CHECK(same_float(u, law));
        }
        tick(); /* the VoltageCmd carries the clamped voltage */
        FJ_CHECK(fabsf(last_voltage_cmd().voltage) <= 0.2506F);
    }
    FJ_CHECK(positive && negative);
}

static void sync_frame(uint16_t step)
{
    fj_proto_msg_t m;
    memset(&m, 0, sizeof m);
    m.cmd = FJ_CMD_SYNC;
    m.u.sync.step = step;
    send(&plant, &m);
}

/* Lockstep: limits.sync_timeout_periods periods of the port's timer without a Sync fault the
 * drive, counted from the first Sync after ENABLE; each Sync restarts the count. */
static void test_sync_loss_faults_in_periods(void)
{
    const fj_drive_config_t cfg = lab_config();
    start(&cfg);
    FJ_CHECK(!fj_drive_sync_missed(NULL));
    for (int k = 0; k < 20; k++) {
        FJ_CHECK(!fj_drive_sync_missed(&drive)); /* DISABLED: nothing to watch */
    }
    sync_frame(1U); /* a Sync while not ENABLED does not arm it */
    enable();
    for (int k = 0; k < 20; k++) {
        FJ_CHECK(!fj_drive_sync_missed(&drive)); /* no Sync since ENABLE yet: 0 V, not armed */
    }
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_ENABLED);
    for (uint16_t step = 2U; step < 40U; step++) {
        sensor(20, 0, 2048U);
        sync_frame(step);
        tick();
        for (uint32_t m = 0U; m + 1U < limits.sync_timeout_periods; m++) { /* late, but in time */
            FJ_CHECK(!fj_drive_sync_missed(&drive));
        }
    }
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_ENABLED);
    FJ_CHECK(fabsf(fj_drive_voltage(&drive)) > 0.0F);
    FJ_CHECK(fj_drive_sync_missed(&drive)); /* the count reached: SYNC_TIMEOUT, 0 V */
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_FAULT);
    FJ_CHECK(fj_drive_errors(&drive) == FJ_PROTO_FAULT_SYNC_TIMEOUT);
    FJ_CHECK(same_float(fj_drive_voltage(&drive), 0.0F));
    FJ_CHECK(fj_drive_sync_missed(&drive)); /* stays latched */
}

static void test_transmit_room(void)
{
    const fj_drive_config_t cfg = lab_config();
    start(&cfg);
    n_sent = fj_drive_tick(&drive, sent, 1U); /* room for the VoltageCmd only */
    FJ_CHECK(n_sent == 1U);
    FJ_CHECK(drive.heartbeat_due); /* the announcement waits for the next tick */
    tick();
    fj_proto_msg_t hb;
    FJ_CHECK(find_sent(FJ_CMD_HEARTBEAT, &hb));
    FJ_CHECK(!drive.heartbeat_due);
    n_sent = fj_drive_tick(&drive, sent, 0U); /* no room at all: the drive must not run blind */
    FJ_CHECK(n_sent == 0U);
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_FAULT);
    FJ_CHECK(fj_drive_errors(&drive) == FJ_PROTO_FAULT_CAN_TX);
}

static void test_heartbeat_faster_than_the_loop_is_every_period(void)
{
    fj_drive_config_t cfg = lab_config();
    cfg.drive.heartbeat_hz = 1000.0F;
    cfg.core.rate_hz = 400.0F;
    cfg.core.controller.c2 = 300.0F; /* keep c Ts < 2 at 400 Hz */
    cfg.core.controller.c3 = 300.0F;
    cfg.core.controller.c4 = 300.0F;
    cfg.core.controller.c5 = 300.0F;
    cfg.core.controller.omega = 200.0F;
    start(&cfg);
    FJ_CHECK(drive.heartbeat_divider == 1U);
    for (int k = 0; k < 5; k++) {
        tick();
        fj_proto_msg_t hb;
        FJ_CHECK(find_sent(FJ_CMD_HEARTBEAT, &hb));
    }
}

static void test_other_frames(void)
{
    const fj_drive_config_t cfg = lab_config();
    start(&cfg);
    fj_proto_msg_t m;
    memset(&m, 0, sizeof m);
    m.cmd = FJ_CMD_SYNC;
    m.u.sync.step = 4321U;
    m.u.sync.time_us = 4321000U;
    send(&plant, &m);
    memset(&m, 0, sizeof m);
    m.cmd = FJ_CMD_SENSOR_AUX;
    m.u.sensor_aux.bus_voltage = 12.0F;
    send(&plant, &m);
    tick();
    FJ_CHECK(last_voltage_cmd().step == 4321U); /* lockstep: the answer names its step */
    FJ_CHECK(fj_drive_frames_rejected(&drive) == 0U);
    fj_can_frame_t f;
    memset(&m, 0, sizeof m);
    m.node = (uint8_t)NODE;
    m.cmd = FJ_CMD_SYNC;
    FJ_CHECK(fj_proto_tx_encode(&plant, &m, &f) == FJ_PROTO_OK);
    f.data[0] ^= 1U; /* a corrupted Sync is not a Sensor frame: no sensor E2E flag */
    fj_drive_receive(&drive, &f);
    FJ_CHECK(!drive.sensor_e2e_failed);
    f.id = FJ_PROTO_CAN_ID(NODE, 31U);
    fj_drive_receive(&drive, &f);
    FJ_CHECK(fj_drive_frames_rejected(&drive) == 2U);
    fj_drive_receive(NULL, &f); /* ignored, no crash */
}

/* Encodes msg as a frame from tx to this node and hands it to the drive: what it accepted. */
static fj_drive_rx_t receive_msg(fj_proto_tx_t *tx, fj_proto_msg_t *m)
{
    fj_can_frame_t f;
    m->node = (uint8_t)NODE;
    FJ_CHECK(fj_proto_tx_encode(tx, m, &f) == FJ_PROTO_OK);
    return fj_drive_receive(&drive, &f);
}

static void test_receive_says_what_it_accepted(void)
{
    const fj_drive_config_t cfg = lab_config();
    start(&cfg);
    fj_proto_msg_t m;
    memset(&m, 0, sizeof m);
    m.cmd = FJ_CMD_SYNC;
    fj_drive_rx_t rx = receive_msg(&plant, &m);
    FJ_CHECK(rx == (FJ_DRIVE_RX_ACCEPTED | FJ_DRIVE_RX_SYNC));
    FJ_CHECK(FJ_DRIVE_RX_CMD(rx) == (uint32_t)FJ_CMD_SYNC);
    memset(&m, 0, sizeof m);
    m.cmd = FJ_CMD_SENSOR;
    m.u.sensor.current_code = 2048U;
    rx = receive_msg(&plant, &m);
    FJ_CHECK(rx == (FJ_DRIVE_RX_ACCEPTED | FJ_DRIVE_RX_SAMPLE | ((uint32_t)FJ_CMD_SENSOR << FJ_DRIVE_RX_CMD_SHIFT)));
    memset(&m, 0, sizeof m);
    m.cmd = FJ_CMD_SENSOR_AUX;
    m.u.sensor_aux.bus_voltage = 12.0F;
    rx = receive_msg(&plant, &m);
    FJ_CHECK(rx == (FJ_DRIVE_RX_ACCEPTED | ((uint32_t)FJ_CMD_SENSOR_AUX << FJ_DRIVE_RX_CMD_SHIFT)));
    memset(&m, 0, sizeof m);
    m.cmd = FJ_CMD_STATE_REQUEST;
    m.u.state_request.request = (uint8_t)FJ_REQ_READY;
    m.u.state_request.seq = 1U;
    rx = receive_msg(&host, &m);
    FJ_CHECK((rx & FJ_DRIVE_RX_REQUEST) != 0U);
    FJ_CHECK(FJ_DRIVE_RX_CMD(rx) == (uint32_t)FJ_CMD_STATE_REQUEST);
    memset(&m, 0, sizeof m);
    m.cmd = FJ_CMD_PARAM_REQUEST;
    m.u.param_request.op = (uint8_t)FJ_PARAM_OP_READ;
    rx = receive_msg(&host, &m);
    FJ_CHECK(rx ==
             (FJ_DRIVE_RX_ACCEPTED | FJ_DRIVE_RX_REQUEST | ((uint32_t)FJ_CMD_PARAM_REQUEST << FJ_DRIVE_RX_CMD_SHIFT)));
    memset(&m, 0, sizeof m);
    m.cmd = FJ_CMD_REFERENCE;
    m.u.reference.field = (uint8_t)FJ_REF_FIELD_OMEGA;
    m.u.reference.omega = 1.0F;
    rx = receive_msg(&host, &m);
    FJ_CHECK(rx ==
             (FJ_DRIVE_RX_ACCEPTED | FJ_DRIVE_RX_REQUEST | ((uint32_t)FJ_CMD_REFERENCE << FJ_DRIVE_RX_CMD_SHIFT)));
    FJ_CHECK(fj_drive_receive(&drive, NULL) == 0U);
    /* The accessors a port reads instead of the struct. */
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_READY);
    FJ_CHECK(fj_drive_errors(&drive) == 0U);
    FJ_CHECK(fj_drive_node(&drive) == NODE);
    FJ_CHECK(same_float(fj_drive_rate_hz(&drive), 1000.0F));
    FJ_CHECK(fj_drive_period_us(&drive) == 1000U);
    FJ_CHECK(fj_drive_frames_rejected(&drive) == 0U);
    FJ_CHECK(fj_drive_requests_refused(&drive) == 0U);
    FJ_CHECK(fj_drive_state(NULL) == FJ_STATE_DISABLED);
    FJ_CHECK(fj_drive_errors(NULL) == 0U);
    FJ_CHECK(fj_drive_node(NULL) == 0U);
    FJ_CHECK(same_float(fj_drive_rate_hz(NULL), 0.0F));
    FJ_CHECK(fj_drive_period_us(NULL) == 0U);
    FJ_CHECK(fj_drive_frames_rejected(NULL) == 0U);
    FJ_CHECK(fj_drive_requests_refused(NULL) == 0U);
    fj_drive_config_t bad = cfg;
    bad.core.rate_hz = -1.0F;
    FJ_CHECK(fj_drive_init(&drive, &bad, &limits, NULL) != FJ_OK); /* a refused set leaves no period */
    FJ_CHECK(fj_drive_period_us(&drive) == 0U);
}

static void test_telemetry_off(void)
{
    fj_drive_config_t cfg = lab_config();
    cfg.drive.telemetry_divider = 0U;
    start(&cfg);
    enable();
    for (int k = 0; k < 20; k++) {
        sensor(0, 0, 2048U);
        tick();
        fj_proto_msg_t m;
        FJ_CHECK(!find_sent(FJ_CMD_TELEMETRY, &m));
    }
}

static void test_invariants_detect_corruption(void)
{
    const fj_drive_config_t cfg = lab_config();
    start(&cfg);
    FJ_CHECK(fj_drive_invariants_hold(&drive));
    fj_drive_t bad = drive;
    bad.voltage = 1.0F; /* a voltage while DISABLED */
    FJ_CHECK(!fj_drive_invariants_hold(&bad));
    bad = drive;
    bad.state = FJ_STATE_ENABLED;
    bad.voltage = NAN;
    FJ_CHECK(!fj_drive_invariants_hold(&bad));
    bad.voltage = 100.0F; /* beyond u_N */
    FJ_CHECK(!fj_drive_invariants_hold(&bad));
    bad = drive;
    bad.cfg.core.controller.u_N = 20.0F; /* beyond the supply */
    FJ_CHECK(!fj_drive_invariants_hold(&bad));
    bad = drive;
    bad.state = FJ_STATE_FAULT; /* a fault without a reason */
    FJ_CHECK(!fj_drive_invariants_hold(&bad));
    bad.state = (fj_proto_state_t)7;
    FJ_CHECK(!fj_drive_invariants_hold(&bad));
}

/* The board's page: once after the first fj_drive_set_board in any state (the reset cause after
 * boot), then in the rotation while ENABLED, its values held within the page's ranges. */
static void test_board_page(void)
{
    fj_drive_config_t cfg = lab_config();
    cfg.drive.telemetry_divider = 1U;
    start(&cfg);
    const fj_drive_board_t board = {0x24U, 23.98F, 2101U}; /* IWDG and PIN flags */
    fj_drive_set_board(&drive, &board);
    fj_drive_set_board(NULL, &board);
    fj_drive_set_board(&drive, NULL);
    tick(); /* DISABLED: no telemetry, but the board's page once */
    fj_proto_msg_t m;
    FJ_CHECK(find_sent(FJ_CMD_TELEMETRY, &m));
    FJ_CHECK_EQ_INT(m.u.telemetry.page, FJ_TELEM_BOARD);
    FJ_CHECK_EQ_INT(m.u.telemetry.reset_flags, 0x24);
    FJ_CHECK_NEAR(m.u.telemetry.bus_voltage, 23.98F, 0.011F); /* 0.02 V resolution */
    FJ_CHECK_EQ_INT(m.u.telemetry.current_offset, 2101);
    tick();
    FJ_CHECK(!find_sent(FJ_CMD_TELEMETRY, &m)); /* once */
    fj_drive_set_board(&drive, &board);         /* an update is not a new announcement */
    tick();
    FJ_CHECK(!find_sent(FJ_CMD_TELEMETRY, &m));
    enable();
    const fj_drive_board_t wild = {0x0CU, 100.0F, 5000U};
    fj_drive_set_board(&drive, &wild);
    bool seen[FJ_TELEM_PAGE_COUNT] = {false};
    for (int k = 0; k < 20; k++) {
        sensor(0, 0, 2048U);
        tick();
        FJ_CHECK(find_sent(FJ_CMD_TELEMETRY, &m));
        seen[m.u.telemetry.page] = true;
        if (m.u.telemetry.page == (uint8_t)FJ_TELEM_BOARD) {
            FJ_CHECK_NEAR(m.u.telemetry.bus_voltage, 81.9F, 0.011F); /* held within the range */
            FJ_CHECK_EQ_INT(m.u.telemetry.current_offset, 4095);
            FJ_CHECK_EQ_INT(m.u.telemetry.reset_flags, 0x0C);
        }
    }
    for (size_t p = 0U; p < FJ_TELEM_PAGE_COUNT; p++) { /* no timing reported: pages 7..9 skipped */
        const bool timing = (p >= (size_t)FJ_TELEM_TIMING_A) && (p <= (size_t)FJ_TELEM_DEADLINES);
        FJ_CHECK_MSG(seen[p] == !timing, "page %u", (unsigned)p);
    }
    const fj_drive_board_t nan_bus = {0U, NAN, 0U};
    fj_drive_set_board(&drive, &nan_bus);
    bool board_seen = false;
    for (int k = 0; k < 20; k++) {
        sensor(0, 0, 2048U);
        tick();
        if (find_sent(FJ_CMD_TELEMETRY, &m) && (m.u.telemetry.page == (uint8_t)FJ_TELEM_BOARD)) {
            board_seen = true;
            FJ_CHECK(same_float(m.u.telemetry.bus_voltage, 0.0F)); /* not finite: 0 */
        }
    }
    FJ_CHECK(board_seen);
}

static void test_timing_pages_and_shutdown(void)
{
    fj_drive_config_t cfg = lab_config();
    cfg.drive.telemetry_divider = 1U;
    start(&cfg);
    enable();
    const fj_drive_timing_t timing = {1000U, 42U, 130U, 7U, 3U};
    fj_drive_set_timing(&drive, &timing);
    bool seen[FJ_TELEM_PAGE_COUNT] = {false};
    for (int k = 0; k < 20; k++) {
        sensor(0, 0, 2048U);
        tick();
        fj_proto_msg_t m;
        FJ_CHECK(find_sent(FJ_CMD_TELEMETRY, &m));
        seen[m.u.telemetry.page] = true;
        if (m.u.telemetry.page == (uint8_t)FJ_TELEM_TIMING_A) {
            FJ_CHECK((m.u.telemetry.period_us == 1000U) && (m.u.telemetry.compute_us == 42U));
        }
        if (m.u.telemetry.page == (uint8_t)FJ_TELEM_TIMING_B) {
            FJ_CHECK((m.u.telemetry.latency_us == 130U) && (m.u.telemetry.jitter_us == 7U));
        }
        if (m.u.telemetry.page == (uint8_t)FJ_TELEM_DEADLINES) {
            FJ_CHECK(m.u.telemetry.deadline_misses == 3U);
        }
    }
    for (size_t p = 0U; p < FJ_TELEM_PAGE_COUNT; p++) {
        FJ_CHECK(seen[p] == (p != (size_t)FJ_TELEM_BOARD)); /* no board reported here */
    }
    FJ_CHECK(fabsf(fj_drive_voltage(&drive)) > 0.0F);
    fj_drive_shutdown(&drive);
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_DISABLED);
    tick();
    FJ_CHECK(same_float(last_voltage_cmd().voltage, 0.0F));
    fj_proto_msg_t hb;
    FJ_CHECK(find_sent(FJ_CMD_HEARTBEAT, &hb));
    FJ_CHECK(hb.u.heartbeat.state == (uint8_t)FJ_STATE_DISABLED);
    FJ_CHECK(hb.u.heartbeat.deadline_misses == 3U);
    enter_fault_by_watchdog();
    fj_drive_shutdown(&drive); /* a fault stays latched through a shutdown */
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_FAULT);
    fj_drive_shutdown(NULL);
    fj_drive_set_timing(NULL, &timing);
    request(FJ_REQ_FAULT_RESET, 40U);
    enable();
    fj_drive_fault(&drive, 0U); /* no bits: nothing happens */
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_ENABLED);
    fj_drive_fault(&drive, FJ_PROTO_FAULT_SYNC_TIMEOUT); /* seen by the port */
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_FAULT);
    FJ_CHECK(fj_drive_errors(&drive) == FJ_PROTO_FAULT_SYNC_TIMEOUT);
    FJ_CHECK(same_float(fj_drive_voltage(&drive), 0.0F));
    fj_drive_fault(NULL, 1U);
}

static void test_poll_answers_between_periods(void)
{
    const fj_drive_config_t cfg = lab_config();
    start(&cfg);
    FJ_CHECK(fj_drive_poll(&drive, sent, FJ_DRIVE_MAX_TX) == 1U); /* the boot announcement */
    FJ_CHECK(fj_drive_poll(&drive, sent, FJ_DRIVE_MAX_TX) == 0U); /* nothing more is due */
    request(FJ_REQ_READY, 5U);
    n_sent = fj_drive_poll(&drive, sent, FJ_DRIVE_MAX_TX);
    fj_proto_msg_t m;
    FJ_CHECK(find_sent(FJ_CMD_HEARTBEAT, &m));
    FJ_CHECK((m.u.heartbeat.state == (uint8_t)FJ_STATE_READY) && (m.u.heartbeat.seq_echo == 5U));
    fj_proto_msg_t q;
    memset(&q, 0, sizeof q);
    q.cmd = FJ_CMD_PARAM_REQUEST;
    q.u.param_request.op = (uint8_t)FJ_PARAM_OP_READ;
    send(&host, &q);
    n_sent = fj_drive_poll(&drive, sent, FJ_DRIVE_MAX_TX);
    FJ_CHECK(n_sent == 1U);
    FJ_CHECK(find_sent(FJ_CMD_PARAM_RESPONSE, &m));
    FJ_CHECK(fj_drive_poll(NULL, sent, 4U) == 0U);
    FJ_CHECK(fj_drive_poll(&drive, NULL, 4U) == 0U);
    FJ_CHECK(drive.loop.k == 0U); /* polling never runs a control period */
}

static void test_watchdog_arms_at_the_first_sample(void)
{
    const fj_drive_config_t cfg = lab_config();
    start(&cfg);
    enable();
    for (int k = 0; k < 50; k++) { /* enabled, no sensor yet: no fault, and 0 V */
        tick();
        FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_ENABLED);
        FJ_CHECK(same_float(last_voltage_cmd().voltage, 0.0F));
    }
    FJ_CHECK(drive.loop.k == 0U);
    run_enabled(1);
    FJ_CHECK(drive.loop.k == 1U); /* the law starts with the first sample */
    for (uint32_t k = 0U; k < cfg.drive.sensor_timeout_periods; k++) {
        tick();
    }
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_FAULT); /* armed now */
}

static void test_board_samples_drive_the_loop(void)
{
    const fj_drive_config_t cfg = lab_config();
    start(&cfg);
    enable();
    const fj_sensor_sample_t sample = {20, 1400, 2048U}; /* multi-turn counts, as a board reads them */
    for (int k = 0; k < 10; k++) {
        fj_drive_set_sample(&drive, &sample);
        tick();
    }
    FJ_CHECK(drive.loop.k == 10U); /* every sample ran one period of the law */
    FJ_CHECK(drive.sensor.motor_counts == 1400);
    FJ_CHECK(fabsf(fj_drive_voltage(&drive)) > 0.0F);
    FJ_CHECK(drive.rx.count[FJ_PROTO_OK] == 2U); /* only the two state requests came over the bus */
    fj_drive_set_sample(NULL, &sample);
    fj_drive_set_sample(&drive, NULL);
    for (uint32_t k = 0U; k < cfg.drive.sensor_timeout_periods; k++) {
        tick(); /* samples stop: the same watchdog */
    }
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_FAULT);
}

static void test_host_timeout_stops_a_drive_on_its_own_samples(void)
{
    /* drive mode: the board's own samples keep arriving, the host goes silent */
    fj_drive_config_t cfg = lab_config(); /* 1 kHz */
    cfg.drive.host_timeout_ms = 4.5F;     /* 5 periods, rounded up */
    start(&cfg);
    enable();
    const fj_sensor_sample_t sample = {20, 1400, 2048U};
    for (int k = 0; k < 4; k++) {
        fj_drive_set_sample(&drive, &sample);
        tick();
        FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_ENABLED);
    }
    request(FJ_REQ_NONE, 7U); /* a keep-alive: changes nothing else */
    for (int k = 0; k < 4; k++) {
        fj_drive_set_sample(&drive, &sample);
        tick();
        FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_ENABLED);
    }
    FJ_CHECK(fabsf(fj_drive_voltage(&drive)) > 0.0F);
    fj_drive_set_sample(&drive, &sample);
    tick(); /* the fifth period without the host: FAULT at 0 V in this very VoltageCmd */
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_FAULT);
    FJ_CHECK(fj_drive_errors(&drive) == FJ_PROTO_FAULT_HOST_TIMEOUT);
    FJ_CHECK(!last_voltage_cmd().active && same_float(last_voltage_cmd().voltage, 0.0F));
    /* Reference and ParamRequest frames keep it alive too; 0 turns it off */
    cfg.drive.host_timeout_ms = 0.0F;
    start(&cfg);
    enable();
    for (int k = 0; k < 100; k++) {
        fj_drive_set_sample(&drive, &sample);
        tick();
    }
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_ENABLED);
    /* 1.5 ms at 1 kHz: 2 periods; a ParamRequest and a Reference frame keep it alive like a StateRequest */
    cfg.drive.host_timeout_ms = 1.5F;
    start(&cfg);
    enable();
    fj_proto_msg_t param;
    memset(&param, 0, sizeof param);
    param.cmd = FJ_CMD_PARAM_REQUEST;
    param.u.param_request.op = (uint8_t)FJ_PARAM_OP_READ;
    fj_proto_msg_t ref;
    memset(&ref, 0, sizeof ref);
    ref.cmd = FJ_CMD_REFERENCE;
    ref.u.reference.field = (uint8_t)FJ_REF_FIELD_AMPLITUDE;
    ref.u.reference.amplitude = 0.5F;
    fj_drive_set_sample(&drive, &sample);
    tick();
    send(&host, &param);
    fj_drive_set_sample(&drive, &sample);
    tick();
    send(&host, &ref);
    fj_drive_set_sample(&drive, &sample);
    tick();
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_ENABLED);
    fj_drive_set_sample(&drive, &sample);
    tick();
    FJ_CHECK(fj_drive_errors(&drive) == FJ_PROTO_FAULT_HOST_TIMEOUT);
    cfg.drive.host_timeout_ms = 0.001F; /* less than a period: one period */
    start(&cfg);
    enable();
    fj_drive_set_sample(&drive, &sample);
    tick();
    FJ_CHECK(fj_drive_errors(&drive) == FJ_PROTO_FAULT_HOST_TIMEOUT);
}

static void test_found_by_the_fuzzers(void)
{
    /* A vanishing heartbeat rate makes the divider infinite: it is capped, never cast as infinity. */
    fj_drive_config_t cfg = lab_config();
    cfg.drive.heartbeat_hz = 1.0e-30F;
    start(&cfg);
    FJ_CHECK(drive.heartbeat_divider == 4294967040U);
    /* u_N beyond what a VoltageCmd carries, written while READY: refused at the write now (beyond
     * the supply), so ENABLE finds the set it had. */
    cfg = lab_config();
    start(&cfg);
    request(FJ_REQ_READY, 1U);
    const fj_proto_param_response_t r = param(FJ_PARAM_OP_WRITE, "controller.u_N", 0U, FJ_PARAM_FLOAT32, 30.0F, 0);
    FJ_CHECK(r.status == (uint8_t)FJ_PARAM_STATUS_OUT_OF_RANGE);
    request(FJ_REQ_ENABLE, 2U);
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_ENABLED);
    /* The PID baseline with a gear ratio so small that q2/N overflows: a NUMERIC fault at 0 V,
     * not a NaN voltage. */
    cfg = lab_config();
    cfg.core.law = (uint32_t)FJ_LAW_PID;
    cfg.core.nominal.N = 1.0e-37F;
    cfg.core.controller.scaling = false; /* the law is not running; its chain gains would overflow too */
    cfg.core.controller.variant = (uint32_t)FJ_VARIANT_PAPER;    /* nor its nominal model, */
    cfg.core.estimator.method = (uint32_t)FJ_EST_BACKWARD_EULER; /* nor an observer on it */
    start(&cfg);
    enable();
    sensor(0, 400000, 2048U);
    tick();
    FJ_CHECK(fj_drive_state(&drive) == FJ_STATE_FAULT);
    FJ_CHECK(fj_drive_errors(&drive) == FJ_PROTO_FAULT_NUMERIC);
    FJ_CHECK(same_float(fj_drive_voltage(&drive), 0.0F));
    /* The PID's own guard when only the current loop overflows (its gains taken directly). */
    fj_pid_t pid;
    const fj_pid_params_t pp = {0.0F, 0.0F, 0.0F, 0.0F, 0.0F, 3.0e38F, 0.0F, 1.0F};
    FJ_CHECK(fj_pid_init(&pid, &pp, 1.0F, 12.0F, 0.001F) == FJ_OK);
    const float x[5] = {0.0F, 0.0F, 0.0F, 0.0F, -10.0F};
    float u = 1.0F;
    FJ_CHECK(fj_pid_step(&pid, 0.0F, 0.0F, x, &u) == FJ_ERR_NUMERIC);
    FJ_CHECK(same_float(u, 0.0F));
    fj_drive_set_timing(&drive, NULL); /* ignored */
    FJ_CHECK(!drive.timing_valid);
}

int main(void)
{
    fj_drive_limits_default(&limits);
    FJ_RUN(test_init_rejects_an_invalid_configuration);
    FJ_RUN(test_starts_disabled_and_announces_itself);
    FJ_RUN(test_normal_transitions);
    FJ_RUN(test_enable_only_from_ready);
    FJ_RUN(test_fault_is_latched_and_left_only_by_reset);
    FJ_RUN(test_watchdog_faults_with_zero_volts_in_time);
    FJ_RUN(test_corrupted_sensor_frames_count_as_no_data);
    FJ_RUN(test_malformed_frames_are_counted_and_change_nothing);
    FJ_RUN(test_parameter_service);
    FJ_RUN(test_invalid_combination_faults_at_ready_or_enable);
    FJ_RUN(test_sensor_data_the_config_cannot_read_faults);
    FJ_RUN(test_numeric_fault_latches);
    FJ_RUN(test_reference_is_staged_then_committed);
    FJ_RUN(test_written_settings_take_effect);
    FJ_RUN(test_heartbeat_rate_and_telemetry);
    FJ_RUN(test_random_frames_never_break_the_invariants);
    FJ_RUN(test_voltage_limit_must_fit_the_frame);
    FJ_RUN(test_limits_are_checked);
    FJ_RUN(test_no_write_lifts_a_limit);
    FJ_RUN(test_bus_voltage_lowers_the_limit);
    FJ_RUN(test_sync_loss_faults_in_periods);
    FJ_RUN(test_transmit_room);
    FJ_RUN(test_heartbeat_faster_than_the_loop_is_every_period);
    FJ_RUN(test_other_frames);
    FJ_RUN(test_invariants_detect_corruption);
    FJ_RUN(test_receive_says_what_it_accepted);
    FJ_RUN(test_telemetry_off);
    FJ_RUN(test_timing_pages_and_shutdown);
    FJ_RUN(test_board_page);
    FJ_RUN(test_poll_answers_between_periods);
    FJ_RUN(test_watchdog_arms_at_the_first_sample);
    FJ_RUN(test_board_samples_drive_the_loop);
    FJ_RUN(test_host_timeout_stops_a_drive_on_its_own_samples);
    FJ_RUN(test_found_by_the_fuzzers);
    return FJ_TEST_END();
}
