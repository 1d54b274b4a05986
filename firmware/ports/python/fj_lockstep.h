/**
 * fj_lockstep: the emulator's lockstep periods over a SocketCAN socket, compiled (not firmware: the
 * emulator's side of the bus; the package's shared library carries it beside fj_plant).
 *
 * fj_lockstep_run does, period after period, what runs/emulator.py's Emulator.run does for one
 * lockstep period of a run without fault injection or live publishing: the plant side samples
 * (fj_sim_sample), the Sensor frame (and SensorAux every aux_divider periods) and the Sync go out
 * in one sendmmsg, E2E-protected and with a key secured (fj_proto_tx_encode, fj_secoc_protect, the
 * drive's own protocol library), the drive's frames come in (recvmmsg: what is queued, in one call)
 * and pass the host's checks (fj_secoc_verify, fj_proto_receive) until the VoltageCmd answering
 * the period, which then reaches the power stage (fj_sim_command, fj_sim_advance). Every frame is
 * logged with the stamp of the emulator's bus timing model, as Emulator._stamp gives it, so the
 * records and the frame log are those of the Python period, bit for bit
 * (tests/python/test_lockstep_compiled.py runs both over vcan and compares them).
 *
 * It handles only what it can handle exactly as the Python does; anything else goes back to the
 * Python period, which carries on from the same state (the host copies the protocol state and the
 * plant side in before a call and out after it):
 *   - FJ_LOCKSTEP_PYTHON before a period it does not model (a state the sensors cannot read
 *     exactly, a full power-stage queue): Python runs that period;
 *   - FJ_LOCKSTEP_AWAITING after a period's frames went out, at the first received frame that is
 *     not a good VoltageCmd, Heartbeat or Telemetry of the drive (a refusal to count, a resync, a
 *     frame of another node: queue[0], not yet handled, nor logged), on a timeout (no frame for
 *     the socket's SO_RCVTIMEO, which the host sets to its command timeout) or an interrupted
 *     wait: Python waits for that period's command itself;
 *   - FJ_LOCKSTEP_ERROR when sendmmsg or recvmmsg fails (error_number: errno).
 * Frames read ahead of their turn are left in queue[] for the host to read first (link.unread).
 */
#ifndef FJ_LOCKSTEP_H
#define FJ_LOCKSTEP_H

#include <stdbool.h>
#include <stdint.h>

#include "fj_plant.h"
#include "fj_proto.h"
#include "fj_secoc.h"

#ifdef __cplusplus
extern "C" {
#endif

#define FJ_LOCKSTEP_QUEUE      16U /**< frames read ahead at most (one recvmmsg) */
#define FJ_LOCKSTEP_RAW_BYTES  72U /**< CANFD_MTU: one datagram of a raw CAN socket */
#define FJ_LOCKSTEP_PERIOD_LOG 24U /**< log entries one period may add at most before it returns */
#define FJ_LOCKSTEP_LINE_MAX   96U /**< bytes of one candump line at most (fj_lockstep_out_t.text) */
#define FJ_LOCKSTEP_CHANNEL    24U /**< bytes of fj_lockstep_t.channel, its NUL included */

/** Why fj_lockstep_run returned (fj_lockstep_out_t.reason). */
typedef enum {
    FJ_LOCKSTEP_DONE = 0,     /**< periods up to next_k ran; none of next_k (k_end, or the log is full) */
    FJ_LOCKSTEP_PYTHON = 1,   /**< period next_k not started: Python runs it */
    FJ_LOCKSTEP_AWAITING = 2, /**< period next_k's frames went out: Python awaits its VoltageCmd */
    FJ_LOCKSTEP_TIMEOUT = 3,  /**< the same, and no frame came for the socket's timeout */
    FJ_LOCKSTEP_ERROR = 4     /**< a system call failed in period next_k (error_number) */
} fj_lockstep_reason_t;

/** One datagram as read from the socket (struct can_frame or struct canfd_frame). */
typedef struct {
    uint32_t len;
    uint8_t raw[FJ_LOCKSTEP_RAW_BYTES];
} fj_lockstep_raw_t;

/** The emulator's side of one lockstep run: set up by the host, carried from call to call. */
typedef struct {
    /* configuration */
    int32_t fd;                        /**< the raw CAN socket (blocking, SO_RCVTIMEO = the command timeout) */
    uint8_t node;                      /**< the drive's node */
    bool keyed;                        /**< secured frames (a key in sec_tx and sec_rx) */
    double period_s;                   /**< Ts */
    double frame_s;                    /**< the bus timing model's frame time, s (plant/timing.py) */
    float bus_voltage;                 /**< SensorAux.bus_voltage, V */
    double u_limit;                    /**< |VoltageCmd.voltage| accepted at most, V (controller.u_N + 1e-9) */
    double command_timeout_s;          /**< a wait after frames that are not the answer, at most */
    uint32_t aux_divider;              /**< SensorAux every this many periods (plant/timing.py AUX_DIVIDER) */
    uint32_t round_trip_every;         /**< the round trip is timed every this many periods */
    char channel[FJ_LOCKSTEP_CHANNEL]; /**< the candump lines' interface name */
    /* the protocol's state, the Python twins' (can/protocol.py Sender, Receiver; can/secoc.py) */
    fj_proto_tx_t tx;
    fj_proto_rx_t rx;
    fj_secoc_tx_t sec_tx;
    fj_secoc_rx_t sec_rx;
    /* the drive as its frames tell it (DriveClient.handle, Emulator.handle) */
    int32_t drive_state;
    uint16_t errors;
    uint8_t seq_echo, frames_rejected, e2e_errors, deadline_misses;
    bool insecure;
    bool heartbeat;      /**< a Heartbeat came in the last call (its fields above) */
    double theta[3];     /**< Telemetry's theta2, theta4, theta5 norms, held */
    double telemetry[2]; /**< Telemetry's v and lambda, held */
    double sensed[3];    /**< x1, x3, x5 of the last Sensor frame, as the drive decodes them */
    /* the log's bus timing and the counts (Emulator.counters) */
    double bus_end;
    uint64_t frames_sent, frames_received, stale_commands, voltage_rejects;
    uint64_t syscalls; /**< sendmmsg, recvmmsg and clock_gettime calls made */
    int32_t error_number;
    /* frames read, not yet handled: queue[0 .. queued - 1] */
    uint32_t queued;
    fj_lockstep_raw_t queue[FJ_LOCKSTEP_QUEUE];
} fj_lockstep_t;

/** Where fj_lockstep_run writes: rows indexed by the period k (arrays of the whole run), the frame
 *  log from entry log_count on, and why it returned. */
typedef struct {
    double *commanded;     /**< u */
    int32_t *status;       /**< 1: the drive is in FAULT */
    int32_t *drive_state;  /**< the drive's state as its last Heartbeat said (-1 before any) */
    double *theta;         /**< 3 a row */
    double *sensed;        /**< 3 a row */
    double *telemetry;     /**< 2 a row */
    double *log_t;         /**< the log clock at the end of the period's exchange */
    double *round_trip_us; /**< NaN where not timed */
    double *truth;         /**< 5 a row: the arm's state at t_k */
    double *applied;       /**< the voltage held at the period's end */
    const double *noise;   /**< the current noise of periods k0 .., or NULL */
    uint32_t log_cap, log_count;
    double *frame_t;
    uint32_t *frame_id;
    uint8_t *frame_len;
    uint8_t *frame_tx;   /**< 1: sent by the emulator */
    uint8_t *frame_data; /**< FJ_CAN_DATA_MAX a row */
    /** With text not NULL, each frame logged is also a line of text[0 .. text_len - 1] (text_cap bytes,
     *  at least FJ_LOCKSTEP_LINE_MAX a log entry), in the candump format the host's log stream writes
     *  (runs/emulator.py CandumpStream: "(T) CHANNEL ID#DATA T", CAN FD "ID##1DATA", a time below
     *  text_first written as text_first); text NULL afterwards if a line found no room (the host
     *  then formats the lines itself). */
    char *text;
    uint32_t text_cap, text_len;
    double text_first;
    uint32_t next_k;
    uint32_t reason; /**< fj_lockstep_reason_t */
} fj_lockstep_out_t;

/** sizeof(fj_lockstep_t) and sizeof(fj_lockstep_out_t), for the host's layout check (core.py). */
size_t fj_lockstep_size(void);
size_t fj_lockstep_out_size(void);

/** Runs lockstep periods k0 .. k_end - 1 (see above); returns out->reason. */
uint32_t fj_lockstep_run(fj_lockstep_t *ls, fj_sim_t *sim, uint32_t k0, uint32_t k_end, fj_lockstep_out_t *out);

#ifdef __cplusplus
}
#endif

#endif /* FJ_LOCKSTEP_H */
