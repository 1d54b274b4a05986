/* fj_proto: flexjoint frames <-> physical values; see fj_proto.h.
 *
 * One generic codec runs on the frame table (fj_proto_table.h, generated
 * from protocol/tools/make_dbc.py's table, as protocol/flexjoint.dbc is). A frame is one 64-bit
 * little-endian word: byte 0 the E2E CRC, bits 8..11 the alive counter (fj_e2e.h), then the
 * signals of the layout that the multiplexer (if any) selects. protocol/vectors/frames.json holds
 * the exact bytes that this codec and the Python one must both give. */
#include "fj_proto.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "fj_proto_table.h"
#include "fj_unwrap.h"

#define DLC FJ_PROTO_DLC

/* Round to nearest, ties away from zero; |x| < 2^23 (callers range-check first). */
static int32_t round_i32(float x)
{
    int32_t i = (int32_t)x; /* truncates toward zero */
    const float frac = x - (float)i;
    if (frac >= 0.5F) {
        i++;
    } else if (frac <= -0.5F) {
        i--;
    }
    return i;
}

static bool has(const fj_sig_desc_t *s, unsigned flag) { return ((unsigned)s->flags & flag) != 0U; }

static bool in_layout(const fj_sig_desc_t *s, uint32_t selected)
{
    return (s->mux == FJ_MUX_ALWAYS) || ((uint32_t)s->mux == selected);
}

/* The low s->length bits (1 .. 32) set: 32-bit operations, cheaper than 64-bit variable shifts on a
 * 32-bit MCU (the codec is a fifth of a drive tick on Cortex-M4F: flexjoint bench). */
static uint32_t low_bits(const fj_sig_desc_t *s)
{
    return (s->length >= 32U) ? (uint32_t)0xFFFFFFFFU : (((uint32_t)1U << s->length) - 1U);
}

static uint64_t field_mask(const fj_sig_desc_t *s) { return (uint64_t)low_bits(s) << s->start; }

static uint32_t field_bits(const fj_sig_desc_t *s, uint64_t word) { return (uint32_t)(word >> s->start) & low_bits(s); }

static bool float_ok(const fj_sig_desc_t *s, float x)
{
    if (has(s, FJ_SIG_FINITE) && !isfinite(x)) {
        return false;
    }
    return !has(s, FJ_SIG_RANGE) || ((x >= s->lo.f) && (x <= s->hi.f)); /* NaN is outside */
}

static bool raw_in_range(const fj_sig_desc_t *s, int64_t raw)
{
    return !has(s, FJ_SIG_RANGE) || ((raw >= (int64_t)s->lo.i) && (raw <= (int64_t)s->hi.i));
}

/* An integer member as int64 (every member type fits). */
static int64_t member_int(const fj_sig_desc_t *s, const uint8_t *p)
{
    switch ((fj_member_t)s->member) {
    case FJ_MEMBER_BOOL: {
        bool b = false;
        memcpy(&b, p, sizeof b);
        return b ? 1 : 0;
    }
    case FJ_MEMBER_U8:
        return (int64_t)*p;
    case FJ_MEMBER_U16: {
        uint16_t v = 0U;
        memcpy(&v, p, sizeof v);
        return (int64_t)v;
    }
    case FJ_MEMBER_U32: {
        uint32_t v = 0U;
        memcpy(&v, p, sizeof v);
        return (int64_t)v;
    }
    case FJ_MEMBER_I32: {
        int32_t v = 0;
        memcpy(&v, p, sizeof v);
        return (int64_t)v;
    }
    case FJ_MEMBER_F32:
    default:
        return 0;
    }
}

/* Stores a decoded integer (in range for the member: the table says so) into its member. */
static void set_member_int(const fj_sig_desc_t *s, uint8_t *p, int64_t v)
{
    switch ((fj_member_t)s->member) {
    case FJ_MEMBER_BOOL: {
        const bool b = (v != 0);
        memcpy(p, &b, sizeof b);
        break;
    }
    case FJ_MEMBER_U8:
        *p = (uint8_t)v;
        break;
    case FJ_MEMBER_U16: {
        const uint16_t x = (uint16_t)v;
        memcpy(p, &x, sizeof x);
        break;
    }
    case FJ_MEMBER_U32: {
        const uint32_t x = (uint32_t)v;
        memcpy(p, &x, sizeof x);
        break;
    }
    case FJ_MEMBER_I32: {
        const int32_t x = (int32_t)v;
        memcpy(p, &x, sizeof x);
        break;
    }
    case FJ_MEMBER_F32:
    default:
        break;
    }
}

/* The wire bits of one member, or FJ_PROTO_ERR_RANGE if its value cannot be sent. */
static fj_proto_result_t to_wire(const fj_sig_desc_t *s, const uint8_t *p, uint32_t *bits)
{
    int64_t v = 0;
    if (s->member == (uint8_t)FJ_MEMBER_F32) {
        float x = 0.0F;
        memcpy(&x, p, sizeof x);
        if (has(s, FJ_SIG_FLOAT)) {
            if (!float_ok(s, x)) {
                return FJ_PROTO_ERR_RANGE;
            }
            memcpy(bits, &x, sizeof *bits);
            return FJ_PROTO_OK;
        }
        /* scaled: the value's range first (NaN fails), then the rounded raw value's */
        if (!((x >= ((float)s->lo.i / s->per_unit)) && (x <= ((float)s->hi.i / s->per_unit)))) {
            return FJ_PROTO_ERR_RANGE;
        }
        v = (int64_t)round_i32(x * s->per_unit);
    } else {
        v = member_int(s, p);
    }
    if (!has(s, FJ_SIG_WRAP)) {
        const int64_t span = (int64_t)1 << s->length;
        const int64_t lo = has(s, FJ_SIG_SIGNED) ? -(span / 2) : 0;
        const int64_t hi = has(s, FJ_SIG_SIGNED) ? ((span / 2) - 1) : (span - 1);
        if ((v < lo) || (v > hi) || !raw_in_range(s, v)) {
            return FJ_PROTO_ERR_RANGE;
        }
    }
    *bits = (uint32_t)((uint64_t)v & 0xFFFFFFFFU); /* two's complement; the caller masks */
    return FJ_PROTO_OK;
}

/* One member from its wire bits, or FJ_PROTO_ERR_RANGE if the value is not allowed. */
static fj_proto_result_t from_wire(const fj_sig_desc_t *s, uint32_t bits, uint8_t *p)
{
    if (has(s, FJ_SIG_FLOAT)) {
        float x = 0.0F;
        memcpy(&x, &bits, sizeof x);
        if (!float_ok(s, x)) {
            return FJ_PROTO_ERR_RANGE;
        }
        memcpy(p, &x, sizeof x);
        return FJ_PROTO_OK;
    }
    const int64_t v = has(s, FJ_SIG_SIGNED) ? (int64_t)fj_sign_extend(bits, s->length) : (int64_t)bits;
    if (!raw_in_range(s, v)) {
        return FJ_PROTO_ERR_RANGE;
    }
    if (has(s, FJ_SIG_SCALED)) {
        const float x = (float)(int32_t)v / s->per_unit;
        memcpy(p, &x, sizeof x);
    } else {
        set_member_int(s, p, v);
    }
    return FJ_PROTO_OK;
}

/* The frame's 8 bytes as a little-endian word, in two 32-bit halves (no 64-bit shifts per byte). */
static uint32_t load_le32(const uint8_t *d)
{
    return (uint32_t)d[0] | ((uint32_t)d[1] << 8U) | ((uint32_t)d[2] << 16U) | ((uint32_t)d[3] << 24U);
}

static uint64_t load_word(const uint8_t *d) { return ((uint64_t)load_le32(&d[4]) << 32U) | load_le32(d); }

static void store_le32(uint32_t v, uint8_t *d)
{
    d[0] = (uint8_t)v;
    d[1] = (uint8_t)(v >> 8U);
    d[2] = (uint8_t)(v >> 16U);
    d[3] = (uint8_t)(v >> 24U);
}

static void store_word(uint64_t w, uint8_t *d)
{
    store_le32((uint32_t)w, d);
    store_le32((uint32_t)(w >> 32U), &d[4]);
}

/* The members of msg's layout packed into d (counter and CRC left to fj_e2e_protect). */
static fj_proto_result_t pack(const fj_proto_msg_t *msg, uint8_t *d)
{
    const fj_frame_desc_t *f = &fj_proto_frame_descs[msg->cmd];
    const uint8_t *base = (const uint8_t *)&msg->u;
    uint32_t selected = FJ_MUX_ALWAYS;
    if (f->mux != FJ_NO_MUX) {
        const fj_sig_desc_t *x = &fj_proto_sigs[f->mux];
        if (to_wire(x, base + x->offset, &selected) != FJ_PROTO_OK) {
            return FJ_PROTO_ERR_RANGE;
        }
    }
    uint64_t w = 0U;
    for (size_t i = f->first; i < (size_t)f->first + f->count; ++i) {
        const fj_sig_desc_t *s = &fj_proto_sigs[i];
        const uint8_t *p = base + s->offset;
        uint32_t bits = 0U;
        if (!in_layout(s, selected)) {
            if (has(s, FJ_SIG_ZERO_ELSE) && (member_int(s, p) != 0)) {
                return FJ_PROTO_ERR_RANGE;
            }
        } else if (to_wire(s, p, &bits) != FJ_PROTO_OK) {
            return FJ_PROTO_ERR_RANGE;
        } else {
            w |= (uint64_t)(bits & low_bits(s)) << s->start;
        }
    }
    store_word(w, d);
    return FJ_PROTO_OK;
}

/* The frame's members into m->u (zeroed by the caller): the multiplexer's range, reserved bits,
 * then every signal's range, in this order (protocol/README.md). */
static fj_proto_result_t unpack(fj_proto_cmd_t cmd, const uint8_t *d, fj_proto_msg_t *m)
{
    const fj_frame_desc_t *f = &fj_proto_frame_descs[cmd];
    uint8_t *base = (uint8_t *)&m->u;
    const uint64_t w = load_word(d);
    uint32_t selected = FJ_MUX_ALWAYS;
    if (f->mux != FJ_NO_MUX) {
        const fj_sig_desc_t *x = &fj_proto_sigs[f->mux];
        selected = field_bits(x, w);
        if (from_wire(x, selected, base + x->offset) != FJ_PROTO_OK) {
            return FJ_PROTO_ERR_RANGE;
        }
    }
    uint64_t used = FJ_PROTO_HEADER_MASK;
    const size_t end = (size_t)f->first + f->count;
    for (size_t i = f->first; i < end; ++i) {
        if (in_layout(&fj_proto_sigs[i], selected)) {
            used |= field_mask(&fj_proto_sigs[i]);
        }
    }
    if ((w & ~used) != 0U) {
        return FJ_PROTO_ERR_RESERVED;
    }
    for (size_t i = f->first; i < end; ++i) {
        const fj_sig_desc_t *s = &fj_proto_sigs[i];
        if (in_layout(s, selected) && (from_wire(s, field_bits(s, w), base + s->offset) != FJ_PROTO_OK)) {
            return FJ_PROTO_ERR_RANGE;
        }
    }
    /* every frame struct starts with e2e_counter (their common initial sequence) */
    m->u.sync.e2e_counter = (uint8_t)(d[1] & FJ_E2E_COUNTER_MASK);
    return FJ_PROTO_OK;
}

/* ------------------------------------------------------------------------------ dispatching */

static bool cmd_known(uint32_t cmd) { return cmd < FJ_PROTO_CMD_COUNT; }

fj_proto_result_t fj_proto_encode(const fj_proto_msg_t *msg, fj_can_frame_t *frame)
{
    if ((msg == NULL) || (frame == NULL)) {
        return FJ_PROTO_ERR_NULL;
    }
    if ((msg->node < 1U) || (msg->node > FJ_PROTO_NODE_MAX)) {
        return FJ_PROTO_ERR_NODE;
    }
    if (!cmd_known((uint32_t)msg->cmd)) {
        return FJ_PROTO_ERR_CMD;
    }
    const uint8_t counter = msg->u.sync.e2e_counter; /* the common initial member */
    if (counter > FJ_E2E_COUNTER_MASK) {
        return FJ_PROTO_ERR_RANGE;
    }
    uint8_t d[DLC];
    const fj_proto_result_t r = pack(msg, d);
    if (r != FJ_PROTO_OK) {
        return r;
    }
    const uint32_t id = FJ_PROTO_CAN_ID(msg->node, msg->cmd);
    fj_e2e_protect((uint16_t)id, counter, d, DLC);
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
    if ((n == 0U) || ((node != FJ_PROTO_NODE_ANY) && (n != (uint32_t)node))) {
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
    r = unpack(cmd, frame->data, &m);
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
    for (size_t i = 0U; i < FJ_PROTO_CMD_COUNT; ++i) {
        fj_e2e_tx_init(&tx->tx[i]);
    }
}

fj_proto_result_t fj_proto_tx_encode(fj_proto_tx_t *tx, const fj_proto_msg_t *msg, fj_can_frame_t *frame)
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
    m.u.sync.e2e_counter = (uint8_t)(c->counter & FJ_E2E_COUNTER_MASK); /* common initial member */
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
    for (size_t i = 0U; i < FJ_PROTO_CMD_COUNT; ++i) {
        fj_e2e_rx_init(&rx->e2e[i], max_delta);
    }
}

fj_proto_result_t fj_proto_receive(fj_proto_rx_t *rx, const fj_can_frame_t *frame, fj_proto_msg_t *out,
                                   fj_e2e_status_t *status)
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

/* ------------------------------------------------------------------------------------ names */

const char *fj_proto_cmd_name(fj_proto_cmd_t cmd)
{
    return cmd_known((uint32_t)cmd) ? fj_proto_cmd_names[(size_t)cmd] : "?";
}

const char *fj_proto_result_name(fj_proto_result_t result)
{
    return ((uint32_t)result < FJ_PROTO_RESULT_COUNT) ? fj_proto_result_names[(size_t)result] : "?";
}

bool fj_proto_secured(uint32_t cmd) { return (cmd < 32U) && (((FJ_PROTO_SECURED_CMDS >> cmd) & 1U) != 0U); }
