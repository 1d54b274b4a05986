/* fj_proto_desc: the types of the frame table that the codec (fj_proto.c) runs on; private to
 * the fj_protocol library.
 *
 * The table itself, fj_proto_table.h (static, included by fj_proto.c alone, so that no data
 * symbol crosses a translation unit of this position-independent library), is generated from
 * protocol/tools/make_dbc.py's table, the one description of the protocol that also writes
 * protocol/flexjoint.dbc (protocol/tools/gen_proto.py; a test fails if the committed file is not
 * what the table gives).
 *
 * A signal of a frame (the E2E header aside) is one fj_sig_desc_t: where its bits are, how they
 * are read (unsigned, two's complement, binary32, scaled), which range is checked, which member
 * of the frame's struct holds it, and which multiplexer value selects it. */
#ifndef FJ_PROTO_DESC_H
#define FJ_PROTO_DESC_H

#include <stdint.h>

#include "fj_proto.h"

/* fj_sig_desc_t.flags */
#define FJ_SIG_SIGNED    0x01U /**< two's complement on the wire (sign-extended when decoded) */
#define FJ_SIG_FLOAT     0x02U /**< IEEE 754 binary32 on the wire, a float member */
#define FJ_SIG_SCALED    0x04U /**< float member, integer raw = round(value * per_unit) */
#define FJ_SIG_RANGE     0x08U /**< lo .. hi checked: .f for FLOAT, .i (raw) for the others */
#define FJ_SIG_WRAP      0x10U /**< any integer accepted, sent modulo 2^length */
#define FJ_SIG_FINITE    0x20U /**< a float that must be finite */
#define FJ_SIG_ZERO_ELSE 0x40U /**< the member must be 0 when the selected layout lacks it */

/** C type of the struct member (fj_sig_desc_t.member). */
typedef enum { FJ_MEMBER_BOOL, FJ_MEMBER_U8, FJ_MEMBER_U16, FJ_MEMBER_U32, FJ_MEMBER_I32, FJ_MEMBER_F32 } fj_member_t;

/** A range bound: .f for binary32 signals, .i (raw) for integer and scaled ones. */
typedef union {
    int32_t i;
    float f;
} fj_bound_t;

#define FJ_MUX_ALWAYS 0xFFU /**< fj_sig_desc_t.mux: the signal is in every layout */
#define FJ_NO_MUX     0xFFU /**< fj_frame_desc_t.mux: the frame is not multiplexed */

typedef struct {
    fj_bound_t lo, hi; /**< with FJ_SIG_RANGE; a scaled value is checked against lo.i / per_unit */
    float per_unit;    /**< FJ_SIG_SCALED: raw steps per unit (1000 for a 0.001 V scale) */
    uint8_t offset;    /**< offsetof the member in the frame's struct (fj_proto_msg_t.u) */
    uint8_t start;     /**< first bit, counted from byte 0 bit 0 (little-endian) */
    uint8_t length;    /**< bits, 1 .. 32 */
    uint8_t member;    /**< fj_member_t */
    uint8_t flags;     /**< FJ_SIG_* */
    uint8_t mux;       /**< multiplexer value that selects the signal, or FJ_MUX_ALWAYS */
} fj_sig_desc_t;

typedef struct {
    uint8_t first; /**< the frame's first signal in fj_proto_sigs */
    uint8_t count; /**< its number of signals */
    uint8_t mux;   /**< index of its multiplexer in fj_proto_sigs, or FJ_NO_MUX */
} fj_frame_desc_t;

/* Names in fixed-size arrays: no table of pointers (no relocations, all in flash). */
#define FJ_PROTO_NAME_SIZE 16U

#endif /* FJ_PROTO_DESC_H */
