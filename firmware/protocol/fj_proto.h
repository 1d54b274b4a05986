/**
 * fj_proto: the flexjoint CAN frames, encoded and decoded with physical values.
 *
 * protocol/flexjoint.dbc is the single source of truth. The bit packing is generated from it at
 * build time (cantools generate_c_source --no-floating-point-numbers into the build directory,
 * private to this library), and so are the range checks; this module adds the node addressing,
 * the E2E header (fj_e2e.h), the float scaling and the rejection of malformed frames.
 * protocol/README.md documents every frame; protocol/vectors/frames.json holds the exact bytes
 * that this codec and emulator/flexjoint/protocol.py must both produce and accept.
 *
 * Addressing: 11-bit CAN ID = node << 5 | cmd, node 1 .. 63 (0 is never valid), cmd 0 .. 9.
 * Every frame has DLC 8, little-endian signals, byte 0 = E2E CRC, byte 1 bits 0..3 = E2E alive
 * counter (data ID = CAN ID). Bits outside the frame's signals are reserved and must be 0.
 *
 * Decoding checks, in this order, each failure with its own code (nothing is written to *out):
 *   FJ_PROTO_ERR_ID        identifier above 0x7FF: extended, RTR or error flags (SocketCAN
 *                          can_id bits 31..29 may be passed through as they are)
 *   FJ_PROTO_ERR_NODE      node 0, or not the expected node (unless FJ_PROTO_NODE_ANY)
 *   FJ_PROTO_ERR_CMD       command not in fj_proto_cmd_t
 *   FJ_PROTO_ERR_DLC       DLC other than 8
 *   FJ_PROTO_ERR_RANGE     unknown multiplexer value (Reference.field, Param*.value_type,
 *                          Telemetry.page)
 *   FJ_PROTO_ERR_RESERVED  a reserved bit set
 *   FJ_PROTO_ERR_RANGE     a signal outside its DBC range or enumeration, or a non-finite float
 *                          where a finite one is required (Param*.value_float)
 * The decoder does not check the E2E CRC and counter: fj_proto_receive() does both, in the order
 * ID/node/cmd/DLC -> E2E -> fields, so that corruption is reported as WRONG_CRC.
 *
 * Encoding validates the message the same way (FJ_PROTO_ERR_NODE/CMD/RANGE) and writes the frame
 * only on success. Physical -> raw rounds to nearest (ties away from zero); encoder counts are
 * sent modulo 2^20 (fj_unwrap.h rebuilds them). No allocation, no I/O, float only.
 */
#ifndef FJ_PROTO_H
#define FJ_PROTO_H

#include <stdbool.h>
#include <stdint.h>

#include "fj_e2e.h"

#define FJ_PROTO_NODE_DEFAULT 1u
#define FJ_PROTO_NODE_MAX 63u
#define FJ_PROTO_NODE_ANY 0u   /**< decode argument: accept any node 1 .. 63 */
#define FJ_PROTO_NODE_SHIFT 5u
#define FJ_PROTO_CMD_MASK 0x1Fu
#define FJ_PROTO_ID_MAX 0x7FFu
#define FJ_PROTO_DLC 8u
#define FJ_PROTO_COUNT_BITS 20u /**< encoder counts travel modulo 2^20 */
#define FJ_PROTO_CAN_ID(node, cmd) ((((uint32_t)(node)) << FJ_PROTO_NODE_SHIFT) | ((uint32_t)(cmd)))

/** Current ADC: 12 bits over +/-5 A, code 2048 is 0 A (Sensor.current_code). */
#define FJ_PROTO_ADC_ZERO 2048u
#define FJ_PROTO_ADC_AMPS_PER_CODE 0.00244140625f /* 5 / 2048, exact */

/** Commands, ordered by priority (lower ID wins arbitration). */
typedef enum {
    FJ_CMD_SYNC = 0,            /**< plant -> drive, lockstep time base, every step */
    FJ_CMD_STATE_REQUEST = 1,   /**< host -> drive, on event */
    FJ_CMD_SENSOR = 2,          /**< plant -> drive, every control period */
    FJ_CMD_VOLTAGE_CMD = 3,     /**< drive -> plant, every control period */
    FJ_CMD_HEARTBEAT = 4,       /**< drive -> host, 10 Hz default and on state change */
    FJ_CMD_SENSOR_AUX = 5,      /**< plant -> drive, 100 Hz */
    FJ_CMD_REFERENCE = 6,       /**< host -> drive, on event */
    FJ_CMD_PARAM_REQUEST = 7,   /**< host -> drive, on event */
    FJ_CMD_PARAM_RESPONSE = 8,  /**< drive -> host, one per request */
    FJ_CMD_TELEMETRY = 9        /**< drive -> host, every telemetry_divider periods */
} fj_proto_cmd_t;
#define FJ_PROTO_CMD_COUNT 10u

typedef enum {
    FJ_PROTO_OK = 0,
    FJ_PROTO_ERR_NULL = 1,     /**< a required pointer was NULL */
    FJ_PROTO_ERR_ID = 2,       /**< not an 11-bit data frame identifier */
    FJ_PROTO_ERR_NODE = 3,     /**< node 0 or another node */
    FJ_PROTO_ERR_CMD = 4,      /**< unknown command */
    FJ_PROTO_ERR_DLC = 5,      /**< DLC is not 8 */
    FJ_PROTO_ERR_RANGE = 6,    /**< a value outside its range or enumeration */
    FJ_PROTO_ERR_RESERVED = 7, /**< a reserved bit is set */
    FJ_PROTO_ERR_E2E = 8       /**< fj_proto_receive only: CRC or counter check failed */
} fj_proto_result_t;
#define FJ_PROTO_RESULT_COUNT 9u

/** A classic CAN frame as the HAL hands it over. */
typedef struct {
    uint32_t id; /**< 11-bit identifier; anything above 0x7FF is rejected (FJ_PROTO_ERR_ID) */
    uint8_t dlc;
    uint8_t data[8];
} fj_can_frame_t;

/* Enumerations carried in frames (the DBC's VAL_ tables). */
typedef enum {
    FJ_REQ_NONE = 0, FJ_REQ_DISABLE = 1, FJ_REQ_READY = 2, FJ_REQ_ENABLE = 3, FJ_REQ_FAULT_RESET = 4
} fj_proto_request_t;
typedef enum {
    FJ_STATE_DISABLED = 0, FJ_STATE_READY = 1, FJ_STATE_ENABLED = 2, FJ_STATE_FAULT = 3
} fj_proto_state_t;
typedef enum {
    FJ_REF_FIELD_COMMIT = 0, FJ_REF_FIELD_AMPLITUDE = 1, FJ_REF_FIELD_OMEGA = 2,
    FJ_REF_FIELD_PHASE = 3, FJ_REF_FIELD_OFFSET = 4, FJ_REF_FIELD_BLEND = 5
} fj_proto_ref_field_t;
typedef enum { FJ_REF_KIND_CONSTANT = 0, FJ_REF_KIND_SINE = 1 } fj_proto_ref_kind_t;
typedef enum { FJ_PARAM_OP_READ = 0, FJ_PARAM_OP_WRITE = 1 } fj_proto_param_op_t;
typedef enum {
    FJ_PARAM_FLOAT32 = 0, FJ_PARAM_INT32 = 1, FJ_PARAM_ERROR = 2 /**< response only */
} fj_proto_value_type_t;
typedef enum {
    FJ_PARAM_STATUS_OK = 0, /**< not on the wire: value_type is FLOAT32 or INT32 */
    FJ_PARAM_STATUS_UNKNOWN_INDEX = 1, FJ_PARAM_STATUS_READ_ONLY = 2,
    FJ_PARAM_STATUS_BAD_TYPE = 3, FJ_PARAM_STATUS_OUT_OF_RANGE = 4,
    FJ_PARAM_STATUS_NOT_FINITE = 5, FJ_PARAM_STATUS_NOT_INTEGER = 6,
    FJ_PARAM_STATUS_REFUSED_STATE = 7, FJ_PARAM_STATUS_FAILED = 8
} fj_proto_param_status_t;
typedef enum {
    FJ_TELEM_TRACKING_ERROR = 0, FJ_TELEM_Y_REF = 1, FJ_TELEM_V = 2, FJ_TELEM_LAMBDA = 3,
    FJ_TELEM_THETA2_NORM = 4, FJ_TELEM_THETA4_NORM = 5, FJ_TELEM_THETA5_NORM = 6,
    FJ_TELEM_TIMING_A = 7, FJ_TELEM_TIMING_B = 8, FJ_TELEM_DEADLINES = 9
} fj_proto_telem_page_t;
#define FJ_TELEM_PAGE_COUNT 10u

/** Heartbeat.errors bits (latched by the drive; see protocol/README.md). */
#define FJ_PROTO_FAULT_SENSOR_TIMEOUT 0x0001u /**< no valid new Sensor frame for N periods */
#define FJ_PROTO_FAULT_SENSOR_E2E 0x0002u     /**< Sensor frames failing E2E */
#define FJ_PROTO_FAULT_SYNC_TIMEOUT 0x0004u   /**< lockstep Sync missing */
#define FJ_PROTO_FAULT_NUMERIC 0x0008u        /**< NaN/Inf in the controller */
#define FJ_PROTO_FAULT_OVERCURRENT 0x0010u
#define FJ_PROTO_FAULT_BUS_VOLTAGE 0x0020u
#define FJ_PROTO_FAULT_CONFIG 0x0040u         /**< invalid parameter set */
#define FJ_PROTO_FAULT_CAN_TX 0x0080u         /**< transmit failure */
#define FJ_PROTO_FAULT_DEADLINE 0x0100u       /**< too many control deadline misses */

/* One struct per frame; field names are the DBC signal names, values are physical.
 * e2e_counter is the frame's alive counter (0 .. 15); the CRC is computed, never stored. */
typedef struct {
    uint8_t e2e_counter;
    uint32_t time_us; /**< simulation time, us, wraps at 2^32 */
    uint16_t step;    /**< simulation step, wraps at 2^16 */
} fj_proto_sync_t;

typedef struct {
    uint8_t e2e_counter;
    uint8_t request; /**< fj_proto_request_t */
    uint8_t seq;     /**< echoed by Heartbeat.seq_echo */
} fj_proto_state_request_t;

typedef struct {
    uint8_t e2e_counter;
    uint16_t current_code; /**< ADC code 0 .. 4095 */
    int32_t link_counts;   /**< encode: any count (sent mod 2^20); decode: sign-extended 20 bits */
    int32_t motor_counts;  /**< same */
} fj_proto_sensor_t;

typedef struct {
    uint8_t e2e_counter;
    bool active;            /**< true only when ENABLED */
    float voltage;          /**< V, -24 .. 24, resolution 1 mV */
    uint16_t step;          /**< step answered */
    uint8_t sensor_counter; /**< e2e_counter of the Sensor frame used, 0 .. 15 */
} fj_proto_voltage_cmd_t;

typedef struct {
    uint8_t e2e_counter;
    uint8_t state;    /**< fj_proto_state_t */
    uint16_t errors;  /**< FJ_PROTO_FAULT_* bits */
    uint8_t seq_echo; /**< seq of the last accepted StateRequest */
    uint8_t frames_rejected;
    uint8_t e2e_errors;
    uint8_t deadline_misses;
} fj_proto_heartbeat_t;

typedef struct {
    uint8_t e2e_counter;
    float bus_voltage; /**< V, 0 .. 60, resolution 1 mV */
} fj_proto_sensor_aux_t;

typedef struct {
    uint8_t e2e_counter;
    uint8_t field;   /**< fj_proto_ref_field_t: which member below the frame carries */
    uint8_t kind;    /**< field COMMIT: fj_proto_ref_kind_t */
    float amplitude; /**< field AMPLITUDE: rad, -10 .. 10 */
    float omega;     /**< field OMEGA: rad/s, 0 .. 1000 */
    float phase;     /**< field PHASE: rad, -10 .. 10 */
    float offset;    /**< field OFFSET: rad, -10 .. 10 */
    float blend_s;   /**< field BLEND: s, 0 .. 100 */
} fj_proto_reference_t;

typedef struct {
    uint8_t e2e_counter;
    uint8_t op;          /**< fj_proto_param_op_t */
    uint8_t value_type;  /**< FJ_PARAM_FLOAT32 or FJ_PARAM_INT32 */
    uint16_t index;
    float value_float;   /**< value_type FLOAT32: finite */
    int32_t value_int;   /**< value_type INT32 */
} fj_proto_param_request_t;

typedef struct {
    uint8_t e2e_counter;
    uint8_t op;          /**< echo */
    uint8_t value_type;  /**< FLOAT32, INT32 or ERROR */
    uint16_t index;      /**< echo */
    float value_float;   /**< value_type FLOAT32: finite */
    int32_t value_int;   /**< value_type INT32 */
    uint8_t status;      /**< value_type ERROR: fj_proto_param_status_t 1 .. 8; else 0 */
} fj_proto_param_response_t;

typedef struct {
    uint8_t e2e_counter;
    uint8_t page;   /**< fj_proto_telem_page_t: which members below the frame carries */
    uint16_t step;  /**< control step of the values (every page) */
    float tracking_error, y_ref, v, lambda, theta2_norm, theta4_norm, theta5_norm; /* 0 .. 6 */
    uint16_t period_us, compute_us; /**< page TIMING_A */
    uint16_t latency_us, jitter_us; /**< page TIMING_B */
    uint32_t deadline_misses;       /**< page DEADLINES */
} fj_proto_telemetry_t;

/** Any frame: node and command select the member of u. */
typedef struct {
    uint8_t node;
    fj_proto_cmd_t cmd;
    union {
        fj_proto_sync_t sync;
        fj_proto_state_request_t state_request;
        fj_proto_sensor_t sensor;
        fj_proto_voltage_cmd_t voltage_cmd;
        fj_proto_heartbeat_t heartbeat;
        fj_proto_sensor_aux_t sensor_aux;
        fj_proto_reference_t reference;
        fj_proto_param_request_t param_request;
        fj_proto_param_response_t param_response;
        fj_proto_telemetry_t telemetry;
    } u;
} fj_proto_msg_t;

/** Sender: node id and one alive counter per command. */
typedef struct {
    uint8_t node;
    fj_e2e_tx_t tx[FJ_PROTO_CMD_COUNT];
} fj_proto_tx_t;

/** Receiver of one node: one E2E state per command, counts of every outcome. A bus monitor
 *  that watches several nodes uses one receiver per node (FJ_PROTO_NODE_ANY would make the nodes
 *  share their E2E states). */
typedef struct {
    uint8_t node;                          /**< expected node 1 .. 63 */
    fj_e2e_rx_t e2e[FJ_PROTO_CMD_COUNT];
    /** Frames by outcome: count[FJ_PROTO_OK] accepted, count[e] rejected with e. */
    uint32_t count[FJ_PROTO_RESULT_COUNT];
    /** E2E failures by status; e2e_lost sums the frames missed before OK_SOME_LOST. */
    uint32_t e2e_wrong_crc, e2e_repeated, e2e_wrong_sequence, e2e_lost;
} fj_proto_rx_t;

/** Encodes msg into *frame (ID, DLC 8, data with counter and CRC); *frame untouched on error. */
fj_proto_result_t fj_proto_encode(const fj_proto_msg_t *msg, fj_can_frame_t *frame);

/** Decodes without the E2E check (see above); node: expected node or FJ_PROTO_NODE_ANY. */
fj_proto_result_t fj_proto_decode(const fj_can_frame_t *frame, uint8_t node, fj_proto_msg_t *out);

/** ID, node, command and DLC checks only; *cmd (may be NULL) set on success. */
fj_proto_result_t fj_proto_classify(const fj_can_frame_t *frame, uint8_t node,
                                    fj_proto_cmd_t *cmd);

void fj_proto_tx_init(fj_proto_tx_t *tx, uint8_t node);

/** Encodes *msg for tx's node with tx's next counter for msg->cmd (advanced on success only). */
fj_proto_result_t fj_proto_tx_encode(fj_proto_tx_t *tx, const fj_proto_msg_t *msg,
                                     fj_can_frame_t *frame);

/** Resets a receiver; max_delta: E2E jump accepted as OK_SOME_LOST (1 .. 15). */
void fj_proto_rx_init(fj_proto_rx_t *rx, uint8_t node, uint8_t max_delta);

/**
 * Classifies, E2E-checks and decodes one frame, and counts the outcome in rx.
 * Returns FJ_PROTO_OK with *status OK, OK_SOME_LOST or INITIAL (the data in *out may be used);
 * FJ_PROTO_ERR_E2E with *status WRONG_CRC, REPEATED or WRONG_SEQUENCE; any other error with
 * *status NO_NEW_DATA. status may be NULL. *out is written only on FJ_PROTO_OK.
 */
fj_proto_result_t fj_proto_receive(fj_proto_rx_t *rx, const fj_can_frame_t *frame,
                                   fj_proto_msg_t *out, fj_e2e_status_t *status);

/** Armature current of an ADC code, A: (code - 2048) * 5/2048. */
float fj_proto_adc_to_amps(uint16_t code);

/** Short names: "VoltageCmd" (DBC message name), "ERR_DLC"; "?" if unknown. Never NULL. */
const char *fj_proto_cmd_name(fj_proto_cmd_t cmd);
const char *fj_proto_result_name(fj_proto_result_t result);

#endif /* FJ_PROTO_H */
