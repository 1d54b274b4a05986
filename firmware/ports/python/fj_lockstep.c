/* fj_lockstep: the emulator's lockstep periods over a SocketCAN socket (fj_lockstep.h). Each step
 * is written in the order of the Python it mirrors (runs/emulator.py Emulator.run, _send_sensors,
 * _await_command, _stamp; can/client.py DriveClient.receive), so that the log and the records are
 * the same bit for bit. */
#define _GNU_SOURCE /* NOLINT(bugprone-reserved-identifier,cert-dcl37-c,cert-dcl51-cpp): recvmmsg, sendmmsg */
#include "fj_lockstep.h"

#include <errno.h>
#include <linux/can.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>

#define FJ_INT32_SAFE    2147483000.0 /* |counts| below this stay int32 (Python's ints beyond) */
#define FJ_PERIOD_FRAMES 3U           /* Sensor, SensorAux, Sync */
#define FJ_CLOCK_AFTER   4U           /* non-answers in a period before the clock bounds the wait (see below) */

size_t fj_lockstep_size(void) { return sizeof(fj_lockstep_t); }
size_t fj_lockstep_out_size(void) { return sizeof(fj_lockstep_out_t); }

static double now_s(fj_lockstep_t *ls)
{
    struct timespec ts;
    ls->syscalls += 1U;
    (void)clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* Emulator._stamp: the end of transmission of a frame put on or read from the bus now. */
static double stamp(fj_lockstep_t *ls, double clock)
{
    ls->bus_end = ((ls->bus_end > clock) ? ls->bus_end : clock) + ls->frame_s;
    return ls->bus_end;
}

/* CandumpStream.write of one frame of ours (an 11-bit ID): "(%f) CHANNEL %03X#[#1]HEX T|R\n". */
static void log_line(const fj_lockstep_t *ls, fj_lockstep_out_t *out, double t, uint32_t id, const uint8_t *data,
                     uint32_t len, bool tx)
{
    static const char hex[] = "0123456789ABCDEF";
    char *line = &out->text[out->text_len];
    const size_t room = (size_t)out->text_cap - out->text_len;
    const int head = snprintf(line, room, "(%f) %s %03X#%s", (t < out->text_first) ? out->text_first : t, ls->channel,
                              (unsigned)id, (len > 8U) ? "#1" : "");
    if ((head < 0) || ((size_t)head + ((size_t)2U * len) + 4U > room)) {
        out->text = NULL; /* no room (the host gives FJ_LOCKSTEP_LINE_MAX bytes a log entry): it formats them */
        out->text_len = 0U;
        return;
    }
    size_t n = (size_t)head;
    for (uint32_t i = 0U; i < len; i++) {
        line[n++] = hex[data[i] >> 4U];
        line[n++] = hex[data[i] & 0x0FU];
    }
    line[n++] = ' ';
    line[n++] = tx ? 'T' : 'R';
    line[n++] = '\n';
    out->text_len += (uint32_t)n;
}

static void log_frame(const fj_lockstep_t *ls, fj_lockstep_out_t *out, double t, uint32_t id, const uint8_t *data,
                      uint32_t len, bool tx)
{
    if (out->text != NULL) {
        log_line(ls, out, t, id, data, len, tx);
    }
    const uint32_t i = out->log_count;
    out->frame_t[i] = t;
    out->frame_id[i] = id;
    out->frame_len[i] = (uint8_t)len;
    out->frame_tx[i] = tx ? 1U : 0U;
    memset(&out->frame_data[(size_t)FJ_CAN_DATA_MAX * i], 0, FJ_CAN_DATA_MAX);
    memcpy(&out->frame_data[(size_t)FJ_CAN_DATA_MAX * i], data, len);
    out->log_count = i + 1U;
}

/* Sensors.decode_link / decode_motor and decode_current. */
static double decode_angle(int32_t counts, double cpr, int64_t offset)
{
    return ((double)((int64_t)counts - offset) + 0.5) * FJ_TWO_PI / cpr;
}

static bool counts_fit(double q, double cpr, int64_t offset)
{
    return fabs(q * cpr / FJ_TWO_PI) + fabs((double)offset) < FJ_INT32_SAFE;
}

/* PlantSide.sample: the sensors' reading of the arm at t_k; false for a state the batch does not
 * model exactly (counts beyond int32, where Python's integers take over; a full power-stage queue). */
static bool sample(const fj_sim_t *sim, const double *noise, fj_sensor_sample_t *raw)
{
    return (sim->pending_count < FJ_SIM_PENDING_MAX) && counts_fit(sim->x[0], sim->cpr_link, sim->offset_link) &&
           counts_fit(sim->x[2], sim->cpr_motor, sim->offset_motor) && fj_sim_sample(sim, noise, raw);
}

/* DriveClient.encode of one frame of ours into *f (on the caller's copies of the state). */
static bool encode(fj_proto_tx_t *tx, fj_secoc_tx_t *sec, bool keyed, const fj_proto_msg_t *msg, fj_can_frame_t *f)
{
    if (fj_proto_tx_encode(tx, msg, f) != FJ_PROTO_OK) {
        return false;
    }
    if (keyed && fj_proto_secured(msg->cmd)) {
        if (fj_secoc_protect(sec, (uint16_t)f->id, f->data, FJ_PROTO_DLC, &f->data[FJ_PROTO_DLC]) != FJ_SECOC_OK) {
            return false;
        }
        f->dlc = (uint8_t)FJ_PROTO_FD_LENGTH;
    }
    return true;
}

/* An empty message of ours for the drive: its node and command, every other member 0. */
static void message(const fj_lockstep_t *ls, fj_proto_cmd_t cmd, fj_proto_msg_t *msg)
{
    memset(msg, 0, sizeof *msg);
    msg->node = ls->node;
    msg->cmd = cmd;
}

/* Emulator._send_sensors of period k without faults: the frames of timing.period_frames(k, True).
 * The state advances only when every frame could be built. */
static uint32_t period_frames(fj_lockstep_t *ls, uint32_t k, const fj_sensor_sample_t *raw, fj_can_frame_t *f)
{
    fj_proto_tx_t tx = ls->tx;
    fj_secoc_tx_t sec = ls->sec_tx;
    fj_proto_msg_t msg;
    uint32_t n = 0U;
    message(ls, FJ_CMD_SENSOR, &msg);
    msg.u.sensor.current_code = raw->current_code;
    msg.u.sensor.link_counts = raw->link_counts;
    msg.u.sensor.motor_counts = raw->motor_counts;
    bool ok = encode(&tx, &sec, ls->keyed, &msg, &f[n++]);
    if (k % ls->aux_divider == 0U) {
        message(ls, FJ_CMD_SENSOR_AUX, &msg);
        msg.u.sensor_aux.bus_voltage = ls->bus_voltage;
        ok = ok && encode(&tx, &sec, ls->keyed, &msg, &f[n++]);
    }
    message(ls, FJ_CMD_SYNC, &msg);
    const double t_us = rint((double)k * ls->period_s * 1e6); /* int(round(k * Ts * 1e6)): ties to even */
    msg.u.sync.time_us = (uint32_t)((uint64_t)t_us & 0xFFFFFFFFU);
    msg.u.sync.step = (uint16_t)(k & 0xFFFFU);
    ok = ok && encode(&tx, &sec, ls->keyed, &msg, &f[n++]);
    if (!ok) {
        return 0U;
    }
    ls->tx = tx;
    ls->sec_tx = sec;
    return n;
}

/* link.send_all: every frame in one sendmmsg (the rest again after a partial send). */
static bool send_all(fj_lockstep_t *ls, const fj_can_frame_t *f, uint32_t n)
{
    struct canfd_frame buf[FJ_PERIOD_FRAMES];
    struct iovec iov[FJ_PERIOD_FRAMES];
    struct mmsghdr msg[FJ_PERIOD_FRAMES];
    memset(buf, 0, sizeof buf);
    memset(msg, 0, sizeof msg);
    for (uint32_t i = 0U; i < n; i++) {
        const bool fd = f[i].dlc > 8U;
        buf[i].can_id = f[i].id;
        buf[i].len = f[i].dlc;
        buf[i].flags = fd ? (uint8_t)(CANFD_BRS | CANFD_FDF) : 0U;
        memcpy(buf[i].data, f[i].data, f[i].dlc);
        iov[i].iov_base = &buf[i];
        iov[i].iov_len = fd ? CANFD_MTU : CAN_MTU;
        msg[i].msg_hdr.msg_iov = &iov[i];
        msg[i].msg_hdr.msg_iovlen = 1;
    }
    uint32_t sent = 0U;
    while (sent < n) {
        ls->syscalls += 1U;
        const int got = sendmmsg(ls->fd, &msg[sent], n - sent, 0);
        if (got < 0) {
            if (errno == EINTR) {
                continue;
            }
            ls->error_number = errno;
            return false;
        }
        sent += (uint32_t)got;
    }
    return true;
}

typedef enum { READ_FRAME, READ_NONE, READ_TIMEOUT, READ_INTERRUPTED, READ_ERROR } read_t;

/* Fills the queue when it is empty: what the socket holds, in one recvmmsg; blocking waits for the
 * first frame (SO_RCVTIMEO bounds it), else returns at once. */
static read_t fill(fj_lockstep_t *ls, bool block)
{
    if (ls->queued > 0U) {
        return READ_FRAME;
    }
    struct iovec iov[FJ_LOCKSTEP_QUEUE];
    struct mmsghdr msg[FJ_LOCKSTEP_QUEUE];
    memset(msg, 0, sizeof msg);
    for (uint32_t i = 0U; i < FJ_LOCKSTEP_QUEUE; i++) {
        iov[i].iov_base = ls->queue[i].raw;
        iov[i].iov_len = FJ_LOCKSTEP_RAW_BYTES;
        msg[i].msg_hdr.msg_iov = &iov[i];
        msg[i].msg_hdr.msg_iovlen = 1;
    }
    ls->syscalls += 1U;
    const int got = recvmmsg(ls->fd, msg, FJ_LOCKSTEP_QUEUE, block ? MSG_WAITFORONE : MSG_DONTWAIT, NULL);
    if (got <= 0) {
        if ((got == 0) || (errno == EAGAIN) || (errno == EWOULDBLOCK)) {
            return block ? READ_TIMEOUT : READ_NONE;
        }
        if (errno == EINTR) {
            return READ_INTERRUPTED;
        }
        ls->error_number = errno;
        return READ_ERROR;
    }
    for (int i = 0; i < got; i++) {
        ls->queue[i].len = msg[i].msg_len;
    }
    ls->queued = (uint32_t)got;
    return READ_FRAME;
}

static void pop(fj_lockstep_t *ls)
{
    ls->queued -= 1U;
    memmove(&ls->queue[0], &ls->queue[1], (size_t)ls->queued * sizeof ls->queue[0]);
}

typedef enum { FRAME_OTHER, FRAME_HANDLED, FRAME_ANSWER } frame_t;

/* DriveClient.receive and Emulator.handle of queue[0], when it is a good VoltageCmd, Heartbeat or
 * Telemetry of the drive: the checks run on copies of the state, which only a frame that passes
 * them all commits. Anything else is left in the queue for Python (FRAME_OTHER). */
static frame_t handle(fj_lockstep_t *ls, fj_lockstep_out_t *out, double clock, uint32_t k, double *v)
{
    const fj_lockstep_raw_t *r = &ls->queue[0];
    struct canfd_frame f;
    memcpy(&f, r->raw, sizeof f);
    uint32_t len;
    if (r->len == (uint32_t)CANFD_MTU) {
        len = f.len;
    } else if (r->len == (uint32_t)CAN_MTU) {
        len = (f.len <= 8U) ? f.len : 8U;
    } else {
        return FRAME_OTHER;
    }
    const uint32_t id = f.can_id;
    const uint32_t cmd = id & FJ_PROTO_CMD_MASK;
    if (((id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) != 0U) || (id > FJ_PROTO_ID_MAX) ||
        ((id >> FJ_PROTO_NODE_SHIFT) != (uint32_t)ls->node) ||
        ((cmd != FJ_CMD_VOLTAGE_CMD) && (cmd != FJ_CMD_HEARTBEAT) && (cmd != FJ_CMD_TELEMETRY)) ||
        (len > FJ_CAN_DATA_MAX)) {
        return FRAME_OTHER;
    }
    fj_secoc_rx_t sec = ls->sec_rx;
    fj_can_frame_t payload;
    payload.id = id;
    payload.dlc = (uint8_t)len;
    memcpy(payload.data, f.data, len);
    if (ls->keyed && fj_proto_secured(cmd)) {
        if ((len != FJ_PROTO_FD_LENGTH) ||
            (fj_secoc_verify(&sec, (uint16_t)id, f.data, FJ_PROTO_DLC, &f.data[FJ_PROTO_DLC]) != FJ_SECOC_OK)) {
            return FRAME_OTHER;
        }
        payload.dlc = (uint8_t)FJ_PROTO_DLC;
    }
    fj_proto_rx_t rx = ls->rx;
    fj_proto_msg_t msg;
    if (fj_proto_receive(&rx, &payload, &msg, NULL) != FJ_PROTO_OK) {
        return FRAME_OTHER;
    }
    double volts = 0.0;
    const bool answer = (cmd == FJ_CMD_VOLTAGE_CMD) && (msg.u.voltage_cmd.step == (uint16_t)(k & 0xFFFFU));
    if (answer && msg.u.voltage_cmd.active) { /* the signal as Python decodes it: millivolts times 0.001 */
        volts = (double)lrint((double)msg.u.voltage_cmd.voltage * 1000.0) * 0.001;
    }
    /* the frame passes: counted, logged, its state committed (Emulator._on_received, then the checks) */
    ls->frames_received += 1U;
    log_frame(ls, out, stamp(ls, clock), id, f.data, len, false);
    ls->sec_rx = sec;
    ls->rx = rx;
    pop(ls);
    if (cmd == FJ_CMD_HEARTBEAT) {
        const fj_proto_heartbeat_t *h = &msg.u.heartbeat;
        ls->drive_state = (int32_t)h->state;
        ls->errors = h->errors;
        ls->seq_echo = h->seq_echo;
        ls->frames_rejected = h->frames_rejected;
        ls->e2e_errors = h->e2e_errors;
        ls->deadline_misses = h->deadline_misses;
        ls->insecure = h->insecure;
        ls->heartbeat = true;
        return FRAME_HANDLED;
    }
    if (cmd == FJ_CMD_TELEMETRY) {
        const fj_proto_telemetry_t *t = &msg.u.telemetry;
        switch (t->page) {
        case FJ_TELEM_THETA2_NORM:
            ls->theta[0] = (double)t->theta2_norm;
            break;
        case FJ_TELEM_THETA4_NORM:
            ls->theta[1] = (double)t->theta4_norm;
            break;
        case FJ_TELEM_THETA5_NORM:
            ls->theta[2] = (double)t->theta5_norm;
            break;
        case FJ_TELEM_V:
            ls->telemetry[0] = (double)t->v;
            break;
        case FJ_TELEM_LAMBDA:
            ls->telemetry[1] = (double)t->lambda;
            break;
        default:
            break;
        }
        return FRAME_HANDLED;
    }
    if (!answer) {
        ls->stale_commands += 1U;
        return FRAME_HANDLED;
    }
    if (fabs(volts) > ls->u_limit) { /* Emulator._voltage_of: refused, the wait goes on */
        ls->voltage_rejects += 1U;
        return FRAME_HANDLED;
    }
    *v = volts;
    return FRAME_ANSWER;
}

/* Emulator._await_command: the VoltageCmd answering period k. As in Python, a wait after frames
 * that are not the answer ends command_timeout_s after the first of them; the clock is read only
 * from the FJ_CLOCK_AFTER-th such frame in a period on (a Heartbeat and a Telemetry page come in
 * most periods, and a clock read is a system call in a UML guest), so a drive that babbles is cut
 * off a few frames later than Python would. */
static fj_lockstep_reason_t await_command(fj_lockstep_t *ls, fj_lockstep_out_t *out, double clock, uint32_t k,
                                          double *v)
{
    double end = INFINITY;
    uint32_t others = 0U;
    for (;;) {
        const read_t got = fill(ls, true);
        if (got == READ_TIMEOUT) {
            return FJ_LOCKSTEP_TIMEOUT;
        }
        if (got == READ_INTERRUPTED) {
            return FJ_LOCKSTEP_AWAITING;
        }
        if (got == READ_ERROR) {
            return FJ_LOCKSTEP_ERROR;
        }
        const frame_t h = handle(ls, out, clock, k, v);
        if (h == FRAME_OTHER) {
            return FJ_LOCKSTEP_AWAITING;
        }
        if (h == FRAME_ANSWER) {
            return FJ_LOCKSTEP_DONE;
        }
        if (out->log_count >= out->log_cap) {
            return FJ_LOCKSTEP_AWAITING; /* Python logs the rest */
        }
        others += 1U;
        if (others >= FJ_CLOCK_AFTER) {
            const double now = now_s(ls);
            end = fmin(end, now + ls->command_timeout_s);
            if ((now >= end) && (fill(ls, false) == READ_NONE)) {
                return FJ_LOCKSTEP_TIMEOUT;
            }
        }
    }
}

/* One period k of Emulator.run in lockstep; FJ_LOCKSTEP_DONE when it completed. */
static fj_lockstep_reason_t period(fj_lockstep_t *ls, fj_sim_t *sim, fj_lockstep_out_t *out, uint32_t k,
                                   const double *noise)
{
    fj_sensor_sample_t raw = {0, 0, 0};
    fj_can_frame_t frames[FJ_PERIOD_FRAMES];
    const uint32_t n = sample(sim, noise, &raw) ? period_frames(ls, k, &raw, frames) : 0U;
    if (n == 0U) {
        return FJ_LOCKSTEP_PYTHON;
    }
    memcpy(&out->truth[(size_t)5 * k], sim->x, sizeof sim->x);
    ls->sensed[0] = decode_angle(raw.link_counts, sim->cpr_link, sim->offset_link);
    ls->sensed[1] = decode_angle(raw.motor_counts, sim->cpr_motor, sim->offset_motor);
    ls->sensed[2] = (double)((int64_t)raw.current_code - sim->adc_mid) * sim->lsb_a;
    /* the exchange */
    const double clock = (double)k * ls->period_s;
    if (!send_all(ls, frames, n)) {
        return FJ_LOCKSTEP_ERROR;
    }
    for (uint32_t i = 0U; i < n; i++) {
        log_frame(ls, out, stamp(ls, clock), frames[i].id, frames[i].data, frames[i].dlc, true);
    }
    ls->frames_sent += n;
    const bool timed = (k % ls->round_trip_every) == 0U;
    const double sent = timed ? now_s(ls) : 0.0;
    double u = 0.0;
    const fj_lockstep_reason_t got = await_command(ls, out, clock, k, &u);
    if (got != FJ_LOCKSTEP_DONE) {
        return got;
    }
    out->round_trip_us[k] = timed ? (now_s(ls) - sent) * 1e6 : (double)NAN;
    /* the command reaches the power stage; the arm moves through the period */
    fj_sim_command(sim, k, u);
    fj_sim_advance(sim, k);
    out->applied[k] = sim->applied;
    out->commanded[k] = u;
    out->status[k] = (ls->drive_state == (int32_t)FJ_STATE_FAULT) ? 1 : 0;
    out->drive_state[k] = ls->drive_state;
    memcpy(&out->theta[(size_t)3 * k], ls->theta, sizeof ls->theta);
    memcpy(&out->sensed[(size_t)3 * k], ls->sensed, sizeof ls->sensed);
    memcpy(&out->telemetry[(size_t)2 * k], ls->telemetry, sizeof ls->telemetry);
    out->log_t[k] = (clock > ls->bus_end) ? clock : ls->bus_end;
    return FJ_LOCKSTEP_DONE;
}

uint32_t fj_lockstep_run(fj_lockstep_t *ls, fj_sim_t *sim, uint32_t k0, uint32_t k_end, fj_lockstep_out_t *out)
{
    out->reason = (uint32_t)FJ_LOCKSTEP_DONE;
    out->next_k = k0;
    ls->heartbeat = false;
    if ((sim->schedule_len == 0U) || (sim->schedule_len > FJ_SIM_SCHEDULE_MAX) || (ls->aux_divider == 0U) ||
        (ls->round_trip_every == 0U)) {
        out->reason = (uint32_t)FJ_LOCKSTEP_PYTHON;
        return out->reason;
    }
    for (uint32_t k = k0; k < k_end; ++k) {
        out->next_k = k;
        if (out->log_count + FJ_LOCKSTEP_PERIOD_LOG > out->log_cap) {
            return out->reason; /* DONE: the host empties the log and calls again */
        }
        const fj_lockstep_reason_t done = period(ls, sim, out, k, (out->noise != NULL) ? &out->noise[k - k0] : NULL);
        if (done != FJ_LOCKSTEP_DONE) {
            out->reason = (uint32_t)done;
            return out->reason;
        }
    }
    out->next_k = k_end;
    return out->reason;
}
