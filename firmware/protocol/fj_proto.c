/* fj_proto: flexjoint frames <-> physical values; see fj_proto.h.
 *
 * fj_dbc.h/.c are generated from protocol/flexjoint.dbc at build time (cantools
 * generate_c_source --no-floating-point-numbers --use-float); they pack and unpack raw values
 * and carry the DBC's range checks (*_is_in_range on raw values, *_is_in_phys_range on physical
 * ones). Scale factors live here and are proven against the DBC by protocol/vectors/frames.json.
 *
 * Every decoder unpacks, then repacks and compares: the frame is canonical (no reserved bit set)
 * exactly when the bytes come back unchanged, for every multiplexer layout, as the DBC says. */
#include "fj_proto.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "fj_dbc.h"
#include "fj_unwrap.h"

#define DLC FJ_PROTO_DLC
#define MV_PER_V 1000.0f /* VoltageCmd.voltage, SensorAux.bus_voltage: DBC scale 0.001 V */

/* Round to nearest, ties away from zero; |x| < 2^23 (callers range-check first). */
static int32_t round_i32(float x)
{
    int32_t i = (int32_t)x; /* truncates toward zero */
    const float frac = x - (float)i;
    if (frac >= 0.5f) {
        i++;
    } else if (frac <= -0.5f) {
        i--;
    }
    return i;
}

static bool counter_ok(uint8_t c)
{
    return c <= FJ_E2E_COUNTER_MASK;
}

/* Encoder counts travel as the low 20 bits, two's complement. */
static int32_t count_wire(int32_t counts)
{
    return fj_sign_extend((uint32_t)counts, (uint8_t)FJ_PROTO_COUNT_BITS);
}

static fj_proto_result_t packed(int n)
{
    return (n == (int)DLC) ? FJ_PROTO_OK : FJ_PROTO_ERR_RANGE;
}

/* Result of the repack comparison. */
static fj_proto_result_t canonical(int n, const uint8_t *again, const uint8_t *d)
{
    return ((n == (int)DLC) && (memcmp(again, d, DLC) == 0)) ? FJ_PROTO_OK : FJ_PROTO_ERR_RESERVED;
}

/* ------------------------------------------------------------------------------------ Sync */

static fj_proto_result_t enc_sync(const fj_proto_sync_t *m, uint8_t *d)
{
    struct fj_dbc_sync_t r;
    (void)fj_dbc_sync_init(&r);
    r.e2e_counter = m->e2e_counter;
    r.time_us = m->time_us;
    r.step = m->step;
    return packed(fj_dbc_sync_pack(d, &r, DLC));
}

static fj_proto_result_t dec_sync(const uint8_t *d, fj_proto_sync_t *m)
{
    struct fj_dbc_sync_t r;
    uint8_t again[DLC];
    (void)fj_dbc_sync_init(&r);
    (void)fj_dbc_sync_unpack(&r, d, DLC);
    const fj_proto_result_t c = canonical(fj_dbc_sync_pack(again, &r, DLC), again, d);
    if (c != FJ_PROTO_OK) {
        return c;
    }
    m->e2e_counter = r.e2e_counter;
    m->time_us = r.time_us;
    m->step = r.step;
    return FJ_PROTO_OK;
}

/* ---------------------------------------------------------------------------- StateRequest */

static fj_proto_result_t enc_state_request(const fj_proto_state_request_t *m, uint8_t *d)
{
    if (!fj_dbc_state_request_request_is_in_range(m->request)) {
        return FJ_PROTO_ERR_RANGE;
    }
    struct fj_dbc_state_request_t r;
    (void)fj_dbc_state_request_init(&r);
    r.e2e_counter = m->e2e_counter;
    r.request = m->request;
    r.seq = m->seq;
    return packed(fj_dbc_state_request_pack(d, &r, DLC));
}

static fj_proto_result_t dec_state_request(const uint8_t *d, fj_proto_state_request_t *m)
{
    struct fj_dbc_state_request_t r;
    uint8_t again[DLC];
    (void)fj_dbc_state_request_init(&r);
    (void)fj_dbc_state_request_unpack(&r, d, DLC);
    const fj_proto_result_t c = canonical(fj_dbc_state_request_pack(again, &r, DLC), again, d);
    if (c != FJ_PROTO_OK) {
        return c;
    }
    if (!fj_dbc_state_request_request_is_in_range(r.request)) {
        return FJ_PROTO_ERR_RANGE;
    }
    m->e2e_counter = r.e2e_counter;
    m->request = r.request;
    m->seq = r.seq;
    return FJ_PROTO_OK;
}

/* ---------------------------------------------------------------------------------- Sensor */

static fj_proto_result_t enc_sensor(const fj_proto_sensor_t *m, uint8_t *d)
{
    if (!fj_dbc_sensor_current_code_is_in_range(m->current_code)) {
        return FJ_PROTO_ERR_RANGE;
    }
    struct fj_dbc_sensor_t r;
    (void)fj_dbc_sensor_init(&r);
    r.e2e_counter = m->e2e_counter;
    r.current_code = m->current_code;
    r.link_counts = count_wire(m->link_counts);
    r.motor_counts = count_wire(m->motor_counts);
    return packed(fj_dbc_sensor_pack(d, &r, DLC));
}

static fj_proto_result_t dec_sensor(const uint8_t *d, fj_proto_sensor_t *m)
{
    struct fj_dbc_sensor_t r;
    uint8_t again[DLC];
    (void)fj_dbc_sensor_init(&r);
    (void)fj_dbc_sensor_unpack(&r, d, DLC);
    const fj_proto_result_t c = canonical(fj_dbc_sensor_pack(again, &r, DLC), again, d);
    if (c != FJ_PROTO_OK) {
        return c;
    }
    m->e2e_counter = r.e2e_counter;
    m->current_code = r.current_code;
    m->link_counts = r.link_counts;
    m->motor_counts = r.motor_counts;
    return FJ_PROTO_OK;
}

/* ------------------------------------------------------------------------------ VoltageCmd */

static fj_proto_result_t enc_voltage_cmd(const fj_proto_voltage_cmd_t *m, uint8_t *d)
{
    if (!fj_dbc_voltage_cmd_voltage_is_in_phys_range(m->voltage) ||
        !fj_dbc_voltage_cmd_sensor_counter_is_in_range(m->sensor_counter)) {
        return FJ_PROTO_ERR_RANGE;
    }
    const int32_t mv = round_i32(m->voltage * MV_PER_V);
    if (!fj_dbc_voltage_cmd_voltage_is_in_range((int16_t)mv)) {
        return FJ_PROTO_ERR_RANGE;
    }
    struct fj_dbc_voltage_cmd_t r;
    (void)fj_dbc_voltage_cmd_init(&r);
    r.e2e_counter = m->e2e_counter;
    r.active = m->active ? 1u : 0u;
    r.voltage = (int16_t)mv;
    r.step = m->step;
    r.sensor_counter = m->sensor_counter;
    return packed(fj_dbc_voltage_cmd_pack(d, &r, DLC));
}

static fj_proto_result_t dec_voltage_cmd(const uint8_t *d, fj_proto_voltage_cmd_t *m)
{
    struct fj_dbc_voltage_cmd_t r;
    uint8_t again[DLC];
    (void)fj_dbc_voltage_cmd_init(&r);
    (void)fj_dbc_voltage_cmd_unpack(&r, d, DLC);
    const fj_proto_result_t c = canonical(fj_dbc_voltage_cmd_pack(again, &r, DLC), again, d);
    if (c != FJ_PROTO_OK) {
        return c;
    }
    if (!fj_dbc_voltage_cmd_voltage_is_in_range(r.voltage)) {
        return FJ_PROTO_ERR_RANGE;
    }
    m->e2e_counter = r.e2e_counter;
    m->active = (r.active != 0u);
    m->voltage = (float)r.voltage / MV_PER_V;
    m->step = r.step;
    m->sensor_counter = r.sensor_counter;
    return FJ_PROTO_OK;
}

/* ------------------------------------------------------------------------------- Heartbeat */

static fj_proto_result_t enc_heartbeat(const fj_proto_heartbeat_t *m, uint8_t *d)
{
    if (!fj_dbc_heartbeat_state_is_in_range(m->state)) {
        return FJ_PROTO_ERR_RANGE;
    }
    struct fj_dbc_heartbeat_t r;
    (void)fj_dbc_heartbeat_init(&r);
    r.e2e_counter = m->e2e_counter;
    r.state = m->state;
    r.errors = m->errors;
    r.seq_echo = m->seq_echo;
    r.frames_rejected = m->frames_rejected;
    r.e2e_errors = m->e2e_errors;
    r.deadline_misses = m->deadline_misses;
    return packed(fj_dbc_heartbeat_pack(d, &r, DLC));
}

static fj_proto_result_t dec_heartbeat(const uint8_t *d, fj_proto_heartbeat_t *m)
{
    struct fj_dbc_heartbeat_t r;
    uint8_t again[DLC];
    (void)fj_dbc_heartbeat_init(&r);
    (void)fj_dbc_heartbeat_unpack(&r, d, DLC);
    const fj_proto_result_t c = canonical(fj_dbc_heartbeat_pack(again, &r, DLC), again, d);
    if (c != FJ_PROTO_OK) {
        return c;
    }
    if (!fj_dbc_heartbeat_state_is_in_range(r.state)) {
        return FJ_PROTO_ERR_RANGE;
    }
    m->e2e_counter = r.e2e_counter;
    m->state = r.state;
    m->errors = r.errors;
    m->seq_echo = r.seq_echo;
    m->frames_rejected = r.frames_rejected;
    m->e2e_errors = r.e2e_errors;
    m->deadline_misses = r.deadline_misses;
    return FJ_PROTO_OK;
}

/* ------------------------------------------------------------------------------- SensorAux */

static fj_proto_result_t enc_sensor_aux(const fj_proto_sensor_aux_t *m, uint8_t *d)
{
    if (!fj_dbc_sensor_aux_bus_voltage_is_in_phys_range(m->bus_voltage)) {
        return FJ_PROTO_ERR_RANGE;
    }
    const int32_t mv = round_i32(m->bus_voltage * MV_PER_V);
    if ((mv < 0) || !fj_dbc_sensor_aux_bus_voltage_is_in_range((uint16_t)mv)) {
        return FJ_PROTO_ERR_RANGE;
    }
    struct fj_dbc_sensor_aux_t r;
    (void)fj_dbc_sensor_aux_init(&r);
    r.e2e_counter = m->e2e_counter;
    r.bus_voltage = (uint16_t)mv;
    return packed(fj_dbc_sensor_aux_pack(d, &r, DLC));
}

static fj_proto_result_t dec_sensor_aux(const uint8_t *d, fj_proto_sensor_aux_t *m)
{
    struct fj_dbc_sensor_aux_t r;
    uint8_t again[DLC];
    (void)fj_dbc_sensor_aux_init(&r);
    (void)fj_dbc_sensor_aux_unpack(&r, d, DLC);
    const fj_proto_result_t c = canonical(fj_dbc_sensor_aux_pack(again, &r, DLC), again, d);
    if (c != FJ_PROTO_OK) {
        return c;
    }
    if (!fj_dbc_sensor_aux_bus_voltage_is_in_range(r.bus_voltage)) {
        return FJ_PROTO_ERR_RANGE;
    }
    m->e2e_counter = r.e2e_counter;
    m->bus_voltage = (float)r.bus_voltage / MV_PER_V;
    return FJ_PROTO_OK;
}

/* ------------------------------------------------------------------------------- Reference */

/* Range of the member selected by r->field (the multiplexer must be in range). */
static bool reference_selected_ok(const struct fj_dbc_reference_t *r)
{
    switch (r->field) {
    case FJ_REF_FIELD_COMMIT:
        return fj_dbc_reference_kind_is_in_range(r->kind);
    case FJ_REF_FIELD_AMPLITUDE:
        return fj_dbc_reference_amplitude_is_in_range(r->amplitude);
    case FJ_REF_FIELD_OMEGA:
        return fj_dbc_reference_omega_is_in_range(r->omega);
    case FJ_REF_FIELD_PHASE:
        return fj_dbc_reference_phase_is_in_range(r->phase);
    case FJ_REF_FIELD_OFFSET:
        return fj_dbc_reference_offset_is_in_range(r->offset);
    case FJ_REF_FIELD_BLEND:
        return fj_dbc_reference_blend_s_is_in_range(r->blend_s);
    default:
        return false;
    }
}

static fj_proto_result_t enc_reference(const fj_proto_reference_t *m, uint8_t *d)
{
    struct fj_dbc_reference_t r;
    (void)fj_dbc_reference_init(&r);
    r.e2e_counter = m->e2e_counter;
    r.field = m->field;
    /* Only the selected member travels; the others stay 0 (as the generated pack ignores them). */
    switch (m->field) {
    case FJ_REF_FIELD_COMMIT:
        r.kind = m->kind;
        break;
    case FJ_REF_FIELD_AMPLITUDE:
        r.amplitude = m->amplitude;
        break;
    case FJ_REF_FIELD_OMEGA:
        r.omega = m->omega;
        break;
    case FJ_REF_FIELD_PHASE:
        r.phase = m->phase;
        break;
    case FJ_REF_FIELD_OFFSET:
        r.offset = m->offset;
        break;
    case FJ_REF_FIELD_BLEND:
        r.blend_s = m->blend_s;
        break;
    default:
        return FJ_PROTO_ERR_RANGE;
    }
    if (!reference_selected_ok(&r)) {
        return FJ_PROTO_ERR_RANGE;
    }
    return packed(fj_dbc_reference_pack(d, &r, DLC));
}

static fj_proto_result_t dec_reference(const uint8_t *d, fj_proto_reference_t *m)
{
    struct fj_dbc_reference_t r;
    uint8_t again[DLC];
    (void)fj_dbc_reference_init(&r);
    (void)fj_dbc_reference_unpack(&r, d, DLC);
    if (!fj_dbc_reference_field_is_in_range(r.field)) {
        return FJ_PROTO_ERR_RANGE;
    }
    const fj_proto_result_t c = canonical(fj_dbc_reference_pack(again, &r, DLC), again, d);
    if (c != FJ_PROTO_OK) {
        return c;
    }
    if (!reference_selected_ok(&r)) {
        return FJ_PROTO_ERR_RANGE;
    }
    memset(m, 0, sizeof *m);
    m->e2e_counter = r.e2e_counter;
    m->field = r.field;
    m->kind = r.kind;
    m->amplitude = r.amplitude;
    m->omega = r.omega;
    m->phase = r.phase;
    m->offset = r.offset;
    m->blend_s = r.blend_s;
    return FJ_PROTO_OK;
}

/* ------------------------------------------------------------------- ParamRequest/Response */

static fj_proto_result_t enc_param_request(const fj_proto_param_request_t *m, uint8_t *d)
{
    if (!fj_dbc_param_request_op_is_in_range(m->op) ||
        !fj_dbc_param_request_value_type_is_in_range(m->value_type)) {
        return FJ_PROTO_ERR_RANGE;
    }
    struct fj_dbc_param_request_t r;
    (void)fj_dbc_param_request_init(&r);
    r.e2e_counter = m->e2e_counter;
    r.op = m->op;
    r.value_type = m->value_type;
    r.index = m->index;
    if (m->value_type == (uint8_t)FJ_PARAM_FLOAT32) {
        if (!isfinite(m->value_float)) {
            return FJ_PROTO_ERR_RANGE;
        }
        r.value_float = m->value_float;
    } else {
        r.value_int = m->value_int;
    }
    return packed(fj_dbc_param_request_pack(d, &r, DLC));
}

static fj_proto_result_t dec_param_request(const uint8_t *d, fj_proto_param_request_t *m)
{
    struct fj_dbc_param_request_t r;
    uint8_t again[DLC];
    (void)fj_dbc_param_request_init(&r);
    (void)fj_dbc_param_request_unpack(&r, d, DLC);
    if (!fj_dbc_param_request_value_type_is_in_range(r.value_type)) {
        return FJ_PROTO_ERR_RANGE;
    }
    const fj_proto_result_t c = canonical(fj_dbc_param_request_pack(again, &r, DLC), again, d);
    if (c != FJ_PROTO_OK) {
        return c;
    }
    if ((r.value_type == (uint8_t)FJ_PARAM_FLOAT32) && !isfinite(r.value_float)) {
        return FJ_PROTO_ERR_RANGE;
    }
    memset(m, 0, sizeof *m);
    m->e2e_counter = r.e2e_counter;
    m->op = r.op;
    m->value_type = r.value_type;
    m->index = r.index;
    if (r.value_type == (uint8_t)FJ_PARAM_FLOAT32) {
        m->value_float = r.value_float;
    } else {
        m->value_int = r.value_int;
    }
    return FJ_PROTO_OK;
}

static fj_proto_result_t enc_param_response(const fj_proto_param_response_t *m, uint8_t *d)
{
    if (!fj_dbc_param_response_op_is_in_range(m->op) ||
        !fj_dbc_param_response_value_type_is_in_range(m->value_type)) {
        return FJ_PROTO_ERR_RANGE;
    }
    struct fj_dbc_param_response_t r;
    (void)fj_dbc_param_response_init(&r);
    r.e2e_counter = m->e2e_counter;
    r.op = m->op;
    r.value_type = m->value_type;
    r.index = m->index;
    if (m->value_type == (uint8_t)FJ_PARAM_ERROR) {
        if (!fj_dbc_param_response_status_is_in_range(m->status)) {
            return FJ_PROTO_ERR_RANGE;
        }
        r.status = m->status;
    } else if (m->status != (uint8_t)FJ_PARAM_STATUS_OK) {
        return FJ_PROTO_ERR_RANGE; /* a status needs value_type ERROR */
    } else if (m->value_type == (uint8_t)FJ_PARAM_FLOAT32) {
        if (!isfinite(m->value_float)) {
            return FJ_PROTO_ERR_RANGE;
        }
        r.value_float = m->value_float;
    } else {
        r.value_int = m->value_int;
    }
    return packed(fj_dbc_param_response_pack(d, &r, DLC));
}

static fj_proto_result_t dec_param_response(const uint8_t *d, fj_proto_param_response_t *m)
{
    struct fj_dbc_param_response_t r;
    uint8_t again[DLC];
    (void)fj_dbc_param_response_init(&r);
    (void)fj_dbc_param_response_unpack(&r, d, DLC);
    if (!fj_dbc_param_response_value_type_is_in_range(r.value_type)) {
        return FJ_PROTO_ERR_RANGE;
    }
    const fj_proto_result_t c = canonical(fj_dbc_param_response_pack(again, &r, DLC), again, d);
    if (c != FJ_PROTO_OK) {
        return c;
    }
    if ((r.value_type == (uint8_t)FJ_PARAM_FLOAT32) && !isfinite(r.value_float)) {
        return FJ_PROTO_ERR_RANGE;
    }
    if ((r.value_type == (uint8_t)FJ_PARAM_ERROR) &&
        !fj_dbc_param_response_status_is_in_range(r.status)) {
        return FJ_PROTO_ERR_RANGE;
    }
    memset(m, 0, sizeof *m);
    m->e2e_counter = r.e2e_counter;
    m->op = r.op;
    m->value_type = r.value_type;
    m->index = r.index;
    if (r.value_type == (uint8_t)FJ_PARAM_FLOAT32) {
        m->value_float = r.value_float;
    } else if (r.value_type == (uint8_t)FJ_PARAM_INT32) {
        m->value_int = r.value_int;
    } else {
        m->status = r.status;
    }
    return FJ_PROTO_OK;
}

/* ------------------------------------------------------------------------------- Telemetry */

static fj_proto_result_t enc_telemetry(const fj_proto_telemetry_t *m, uint8_t *d)
{
    struct fj_dbc_telemetry_t r;
    (void)fj_dbc_telemetry_init(&r);
    r.e2e_counter = m->e2e_counter;
    r.page = m->page;
    r.step = m->step;
    switch (m->page) {
    case FJ_TELEM_TRACKING_ERROR:
        r.tracking_error = m->tracking_error;
        break;
    case FJ_TELEM_Y_REF:
        r.y_ref = m->y_ref;
        break;
    case FJ_TELEM_V:
        r.v = m->v;
        break;
    case FJ_TELEM_LAMBDA:
        r.lambda = m->lambda;
        break;
    case FJ_TELEM_THETA2_NORM:
        r.theta2_norm = m->theta2_norm;
        break;
    case FJ_TELEM_THETA4_NORM:
        r.theta4_norm = m->theta4_norm;
        break;
    case FJ_TELEM_THETA5_NORM:
        r.theta5_norm = m->theta5_norm;
        break;
    case FJ_TELEM_TIMING_A:
        r.period_us = m->period_us;
        r.compute_us = m->compute_us;
        break;
    case FJ_TELEM_TIMING_B:
        r.latency_us = m->latency_us;
        r.jitter_us = m->jitter_us;
        break;
    case FJ_TELEM_DEADLINES:
        r.deadline_misses = m->deadline_misses;
        break;
    default:
        return FJ_PROTO_ERR_RANGE;
    }
    return packed(fj_dbc_telemetry_pack(d, &r, DLC));
}

static fj_proto_result_t dec_telemetry(const uint8_t *d, fj_proto_telemetry_t *m)
{
    struct fj_dbc_telemetry_t r;
    uint8_t again[DLC];
    (void)fj_dbc_telemetry_init(&r);
    (void)fj_dbc_telemetry_unpack(&r, d, DLC);
    if (!fj_dbc_telemetry_page_is_in_range(r.page)) {
        return FJ_PROTO_ERR_RANGE;
    }
    const fj_proto_result_t c = canonical(fj_dbc_telemetry_pack(again, &r, DLC), again, d);
    if (c != FJ_PROTO_OK) {
        return c;
    }
    /* Float pages carry any value, NaN included: telemetry reports, it does not command. */
    memset(m, 0, sizeof *m);
    m->e2e_counter = r.e2e_counter;
    m->page = r.page;
    m->step = r.step;
    m->tracking_error = r.tracking_error;
    m->y_ref = r.y_ref;
    m->v = r.v;
    m->lambda = r.lambda;
    m->theta2_norm = r.theta2_norm;
    m->theta4_norm = r.theta4_norm;
    m->theta5_norm = r.theta5_norm;
    m->period_us = r.period_us;
    m->compute_us = r.compute_us;
    m->latency_us = r.latency_us;
    m->jitter_us = r.jitter_us;
    m->deadline_misses = r.deadline_misses;
    return FJ_PROTO_OK;
}

/* ------------------------------------------------------------------------------ dispatching */

static uint8_t msg_counter(const fj_proto_msg_t *msg)
{
    switch (msg->cmd) {
    case FJ_CMD_SYNC:
        return msg->u.sync.e2e_counter;
    case FJ_CMD_STATE_REQUEST:
        return msg->u.state_request.e2e_counter;
    case FJ_CMD_SENSOR:
        return msg->u.sensor.e2e_counter;
    case FJ_CMD_VOLTAGE_CMD:
        return msg->u.voltage_cmd.e2e_counter;
    case FJ_CMD_HEARTBEAT:
        return msg->u.heartbeat.e2e_counter;
    case FJ_CMD_SENSOR_AUX:
        return msg->u.sensor_aux.e2e_counter;
    case FJ_CMD_REFERENCE:
        return msg->u.reference.e2e_counter;
    case FJ_CMD_PARAM_REQUEST:
        return msg->u.param_request.e2e_counter;
    case FJ_CMD_PARAM_RESPONSE:
        return msg->u.param_response.e2e_counter;
    case FJ_CMD_TELEMETRY:
        return msg->u.telemetry.e2e_counter;
    default:
        return 0xFFu;
    }
}

static void set_counter(fj_proto_msg_t *msg, uint8_t c)
{
    switch (msg->cmd) {
    case FJ_CMD_SYNC:
        msg->u.sync.e2e_counter = c;
        break;
    case FJ_CMD_STATE_REQUEST:
        msg->u.state_request.e2e_counter = c;
        break;
    case FJ_CMD_SENSOR:
        msg->u.sensor.e2e_counter = c;
        break;
    case FJ_CMD_VOLTAGE_CMD:
        msg->u.voltage_cmd.e2e_counter = c;
        break;
    case FJ_CMD_HEARTBEAT:
        msg->u.heartbeat.e2e_counter = c;
        break;
    case FJ_CMD_SENSOR_AUX:
        msg->u.sensor_aux.e2e_counter = c;
        break;
    case FJ_CMD_REFERENCE:
        msg->u.reference.e2e_counter = c;
        break;
    case FJ_CMD_PARAM_REQUEST:
        msg->u.param_request.e2e_counter = c;
        break;
    case FJ_CMD_PARAM_RESPONSE:
        msg->u.param_response.e2e_counter = c;
        break;
    case FJ_CMD_TELEMETRY:
        msg->u.telemetry.e2e_counter = c;
        break;
    default:
        break;
    }
}

static bool cmd_known(uint32_t cmd)
{
    return cmd < FJ_PROTO_CMD_COUNT;
}

fj_proto_result_t fj_proto_encode(const fj_proto_msg_t *msg, fj_can_frame_t *frame)
{
    if ((msg == NULL) || (frame == NULL)) {
        return FJ_PROTO_ERR_NULL;
    }
    if ((msg->node < 1u) || (msg->node > FJ_PROTO_NODE_MAX)) {
        return FJ_PROTO_ERR_NODE;
    }
    if (!cmd_known((uint32_t)msg->cmd)) {
        return FJ_PROTO_ERR_CMD;
    }
    if (!counter_ok(msg_counter(msg))) {
        return FJ_PROTO_ERR_RANGE;
    }
    uint8_t d[DLC];
    fj_proto_result_t r = FJ_PROTO_ERR_CMD;
    switch (msg->cmd) {
    case FJ_CMD_SYNC:
        r = enc_sync(&msg->u.sync, d);
        break;
    case FJ_CMD_STATE_REQUEST:
        r = enc_state_request(&msg->u.state_request, d);
        break;
    case FJ_CMD_SENSOR:
        r = enc_sensor(&msg->u.sensor, d);
        break;
    case FJ_CMD_VOLTAGE_CMD:
        r = enc_voltage_cmd(&msg->u.voltage_cmd, d);
        break;
    case FJ_CMD_HEARTBEAT:
        r = enc_heartbeat(&msg->u.heartbeat, d);
        break;
    case FJ_CMD_SENSOR_AUX:
        r = enc_sensor_aux(&msg->u.sensor_aux, d);
        break;
    case FJ_CMD_REFERENCE:
        r = enc_reference(&msg->u.reference, d);
        break;
    case FJ_CMD_PARAM_REQUEST:
        r = enc_param_request(&msg->u.param_request, d);
        break;
    case FJ_CMD_PARAM_RESPONSE:
        r = enc_param_response(&msg->u.param_response, d);
        break;
    case FJ_CMD_TELEMETRY:
        r = enc_telemetry(&msg->u.telemetry, d);
        break;
    default:
        break;
    }
    if (r != FJ_PROTO_OK) {
        return r;
    }
    const uint32_t id = FJ_PROTO_CAN_ID(msg->node, msg->cmd);
    fj_e2e_protect((uint16_t)id, msg_counter(msg), d, DLC);
    frame->id = id;
    frame->dlc = (uint8_t)DLC;
    memcpy(frame->data, d, DLC);
    return FJ_PROTO_OK;
}

fj_proto_result_t fj_proto_classify(const fj_can_frame_t *frame, uint8_t node, fj_proto_cmd_t *cmd)
{
    if (frame == NULL) {
        return FJ_PROTO_ERR_NULL;
    }
    if (frame->id > FJ_PROTO_ID_MAX) {
        return FJ_PROTO_ERR_ID;
    }
    const uint32_t n = frame->id >> FJ_PROTO_NODE_SHIFT;
    if ((n == 0u) || ((node != FJ_PROTO_NODE_ANY) && (n != (uint32_t)node))) {
        return FJ_PROTO_ERR_NODE;
    }
    const uint32_t c = frame->id & FJ_PROTO_CMD_MASK;
    if (!cmd_known(c)) {
        return FJ_PROTO_ERR_CMD;
    }
    if (frame->dlc != DLC) {
        return FJ_PROTO_ERR_DLC;
    }
    if (cmd != NULL) {
        *cmd = (fj_proto_cmd_t)c;
    }
    return FJ_PROTO_OK;
}

fj_proto_result_t fj_proto_decode(const fj_can_frame_t *frame, uint8_t node, fj_proto_msg_t *out)
{
    if (out == NULL) {
        return FJ_PROTO_ERR_NULL;
    }
    fj_proto_cmd_t cmd = FJ_CMD_SYNC;
    fj_proto_result_t r = fj_proto_classify(frame, node, &cmd);
    if (r != FJ_PROTO_OK) {
        return r;
    }
    fj_proto_msg_t m;
    memset(&m, 0, sizeof m);
    m.node = (uint8_t)(frame->id >> FJ_PROTO_NODE_SHIFT);
    m.cmd = cmd;
    const uint8_t *d = frame->data;
    switch (cmd) {
    case FJ_CMD_SYNC:
        r = dec_sync(d, &m.u.sync);
        break;
    case FJ_CMD_STATE_REQUEST:
        r = dec_state_request(d, &m.u.state_request);
        break;
    case FJ_CMD_SENSOR:
        r = dec_sensor(d, &m.u.sensor);
        break;
    case FJ_CMD_VOLTAGE_CMD:
        r = dec_voltage_cmd(d, &m.u.voltage_cmd);
        break;
    case FJ_CMD_HEARTBEAT:
        r = dec_heartbeat(d, &m.u.heartbeat);
        break;
    case FJ_CMD_SENSOR_AUX:
        r = dec_sensor_aux(d, &m.u.sensor_aux);
        break;
    case FJ_CMD_REFERENCE:
        r = dec_reference(d, &m.u.reference);
        break;
    case FJ_CMD_PARAM_REQUEST:
        r = dec_param_request(d, &m.u.param_request);
        break;
    case FJ_CMD_PARAM_RESPONSE:
        r = dec_param_response(d, &m.u.param_response);
        break;
    case FJ_CMD_TELEMETRY:
        r = dec_telemetry(d, &m.u.telemetry);
        break;
    default:
        r = FJ_PROTO_ERR_CMD;
        break;
    }
    if (r == FJ_PROTO_OK) {
        *out = m;
    }
    return r;
}

/* ------------------------------------------------------------------------ sender, receiver */

void fj_proto_tx_init(fj_proto_tx_t *tx, uint8_t node)
{
    if (tx == NULL) {
        return;
    }
    tx->node = node;
    for (size_t i = 0u; i < FJ_PROTO_CMD_COUNT; ++i) {
        fj_e2e_tx_init(&tx->tx[i]);
    }
}

fj_proto_result_t fj_proto_tx_encode(fj_proto_tx_t *tx, const fj_proto_msg_t *msg,
                                     fj_can_frame_t *frame)
{
    if ((tx == NULL) || (msg == NULL) || (frame == NULL)) {
        return FJ_PROTO_ERR_NULL;
    }
    if (!cmd_known((uint32_t)msg->cmd)) {
        return FJ_PROTO_ERR_CMD;
    }
    fj_proto_msg_t m = *msg;
    fj_e2e_tx_t *c = &tx->tx[(size_t)msg->cmd];
    m.node = tx->node;
    set_counter(&m, (uint8_t)(c->counter & FJ_E2E_COUNTER_MASK));
    const fj_proto_result_t r = fj_proto_encode(&m, frame);
    if (r == FJ_PROTO_OK) {
        (void)fj_e2e_tx_next(c);
    }
    return r;
}

void fj_proto_rx_init(fj_proto_rx_t *rx, uint8_t node, uint8_t max_delta)
{
    if (rx == NULL) {
        return;
    }
    memset(rx, 0, sizeof *rx);
    rx->node = node;
    for (size_t i = 0u; i < FJ_PROTO_CMD_COUNT; ++i) {
        fj_e2e_rx_init(&rx->e2e[i], max_delta);
    }
}

fj_proto_result_t fj_proto_receive(fj_proto_rx_t *rx, const fj_can_frame_t *frame,
                                   fj_proto_msg_t *out, fj_e2e_status_t *status)
{
    fj_e2e_status_t st = FJ_E2E_NO_NEW_DATA;
    fj_proto_result_t r = FJ_PROTO_ERR_NULL;
    if ((rx != NULL) && (frame != NULL) && (out != NULL)) {
        fj_proto_cmd_t cmd = FJ_CMD_SYNC;
        r = fj_proto_classify(frame, rx->node, &cmd);
        if (r == FJ_PROTO_OK) {
            fj_e2e_rx_t *e = &rx->e2e[(size_t)cmd];
            st = fj_e2e_check(e, (uint16_t)frame->id, frame->data, DLC);
            if (st == FJ_E2E_WRONG_CRC) {
                rx->e2e_wrong_crc++;
            } else if (st == FJ_E2E_REPEATED) {
                rx->e2e_repeated++;
            } else if (st == FJ_E2E_WRONG_SEQUENCE) {
                rx->e2e_wrong_sequence++;
            } else if (st == FJ_E2E_OK_SOME_LOST) {
                rx->e2e_lost += e->lost;
            } else {
                /* OK, INITIAL: nothing to count */
            }
            r = fj_e2e_status_usable(st) ? fj_proto_decode(frame, rx->node, out) : FJ_PROTO_ERR_E2E;
        }
        rx->count[(size_t)r]++;
    }
    if (status != NULL) {
        *status = st;
    }
    return r;
}

/* ------------------------------------------------------------------------------------ misc */

float fj_proto_adc_to_amps(uint16_t code)
{
    return ((float)code - (float)FJ_PROTO_ADC_ZERO) * FJ_PROTO_ADC_AMPS_PER_CODE;
}

const char *fj_proto_cmd_name(fj_proto_cmd_t cmd)
{
    switch (cmd) {
    case FJ_CMD_SYNC:
        return "Sync";
    case FJ_CMD_STATE_REQUEST:
        return "StateRequest";
    case FJ_CMD_SENSOR:
        return "Sensor";
    case FJ_CMD_VOLTAGE_CMD:
        return "VoltageCmd";
    case FJ_CMD_HEARTBEAT:
        return "Heartbeat";
    case FJ_CMD_SENSOR_AUX:
        return "SensorAux";
    case FJ_CMD_REFERENCE:
        return "Reference";
    case FJ_CMD_PARAM_REQUEST:
        return "ParamRequest";
    case FJ_CMD_PARAM_RESPONSE:
        return "ParamResponse";
    case FJ_CMD_TELEMETRY:
        return "Telemetry";
    default:
        return "?";
    }
}

const char *fj_proto_result_name(fj_proto_result_t result)
{
    switch (result) {
    case FJ_PROTO_OK:
        return "OK";
    case FJ_PROTO_ERR_NULL:
        return "ERR_NULL";
    case FJ_PROTO_ERR_ID:
        return "ERR_ID";
    case FJ_PROTO_ERR_NODE:
        return "ERR_NODE";
    case FJ_PROTO_ERR_CMD:
        return "ERR_CMD";
    case FJ_PROTO_ERR_DLC:
        return "ERR_DLC";
    case FJ_PROTO_ERR_RANGE:
        return "ERR_RANGE";
    case FJ_PROTO_ERR_RESERVED:
        return "ERR_RESERVED";
    case FJ_PROTO_ERR_E2E:
        return "ERR_E2E";
    default:
        return "?";
    }
}
