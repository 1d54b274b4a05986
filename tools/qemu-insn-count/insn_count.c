/*
 * insn_count.c: a QEMU TCG plugin that counts executed guest instructions, in total and in
 * windows opened and closed by the execution of given instructions.
 *
 *   cc -shared -fPIC -O2 -o libinsn_count.so tools/qemu-insn-count/insn_count.c
 *   qemu-system-arm ... -plugin ./libinsn_count.so,mark=0x1234 -d plugin -D counts.log -kernel x.elf
 *
 * Windows: with mark=A, every execution of the instruction at A alternately opens and closes one;
 * with open=A,close=B, executing A opens one (unless open) and executing B closes it (if open),
 * e.g. a function's entry and the return address of one call of it. Bit 0 of an address (the
 * Thumb bit of a function symbol) is ignored. Each closed window is logged as
 * "insn-count window N": the instructions executed from the opening instruction (included) to
 * the closing one (excluded). At exit: "insn-count total N" and, with profile=1, one
 * "insn-count symbol NAME N" per function: the instructions executed inside windows by that
 * function itself (not its callees), named from the ELF's symbols. Output goes through QEMU's log,
 * hence `-d plugin` (and -D FILE to keep it apart from the guest's output).
 *
 * Debian ships no qemu-plugin.h, so the few functions of plugin API version 1 used here are
 * declared below as QEMU 7.2 (Debian 12) declares them; later API versions replaced the inline
 * counter call. One vCPU (the M-profile machines have one); every instruction gets an inline
 * counter increment, so counts are exact and repeatable.
 */
#include <inttypes.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* --- from QEMU's include/qemu/qemu-plugin.h, API version 1 --------------------------------- */
#define QEMU_PLUGIN_EXPORT __attribute__((visibility("default")))
typedef uint64_t qemu_plugin_id_t;
typedef struct qemu_info_t qemu_info_t; /* only passed through */
struct qemu_plugin_tb;
struct qemu_plugin_insn;
enum qemu_plugin_cb_flags { QEMU_PLUGIN_CB_NO_REGS, QEMU_PLUGIN_CB_R_REGS, QEMU_PLUGIN_CB_RW_REGS };
enum qemu_plugin_op { QEMU_PLUGIN_INLINE_ADD_U64 };
typedef void (*qemu_plugin_vcpu_tb_trans_cb_t)(qemu_plugin_id_t id, struct qemu_plugin_tb *tb);
typedef void (*qemu_plugin_vcpu_udata_cb_t)(unsigned int vcpu_index, void *userdata);
typedef void (*qemu_plugin_udata_cb_t)(qemu_plugin_id_t id, void *userdata);
void qemu_plugin_register_vcpu_tb_trans_cb(qemu_plugin_id_t id, qemu_plugin_vcpu_tb_trans_cb_t cb);
void qemu_plugin_register_vcpu_insn_exec_cb(struct qemu_plugin_insn *insn, qemu_plugin_vcpu_udata_cb_t cb,
                                            enum qemu_plugin_cb_flags flags, void *userdata);
void qemu_plugin_register_vcpu_insn_exec_inline(struct qemu_plugin_insn *insn, enum qemu_plugin_op op, void *ptr,
                                                uint64_t imm);
void qemu_plugin_register_atexit_cb(qemu_plugin_id_t id, qemu_plugin_udata_cb_t cb, void *userdata);
size_t qemu_plugin_tb_n_insns(const struct qemu_plugin_tb *tb);
struct qemu_plugin_insn *qemu_plugin_tb_get_insn(const struct qemu_plugin_tb *tb, size_t idx);
uint64_t qemu_plugin_insn_vaddr(const struct qemu_plugin_insn *insn);
const char *qemu_plugin_insn_symbol(const struct qemu_plugin_insn *insn);
void qemu_plugin_outs(const char *string);
QEMU_PLUGIN_EXPORT int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t *info, int argc, char **argv);
/* ------------------------------------------------------------------------------------------- */

QEMU_PLUGIN_EXPORT int qemu_plugin_version = 1;

static uint64_t insns; /* executed instructions, incremented inline */
static uint64_t open_addr;
static uint64_t close_addr;
static int have_open;
static int have_close;
static int window_open;
static uint64_t window_start;

#define MAX_SYMBOLS 512
static int profile;
static const char *symbol_name[MAX_SYMBOLS]; /* slot 0: instructions outside any symbol */
static uint64_t symbol_insns[MAX_SYMBOLS];
static size_t n_symbols = 1;

static size_t symbol_slot(const char *name)
{
    if (name == NULL) {
        return 0;
    }
    for (size_t i = 1; i < n_symbols; i++) {
        if (strcmp(symbol_name[i], name) == 0) {
            return i;
        }
    }
    if (n_symbols == MAX_SYMBOLS) {
        return 0;
    }
    const size_t len = strlen(name) + 1;
    char *copy = malloc(len);
    if (copy == NULL) {
        return 0;
    }
    memcpy(copy, name, len);
    symbol_name[n_symbols] = copy;
    return n_symbols++;
}

static void on_insn(unsigned int vcpu_index, void *userdata)
{
    (void)vcpu_index;
    if (window_open) {
        symbol_insns[(uintptr_t)userdata]++;
    }
}

static void on_open(unsigned int vcpu_index, void *userdata)
{
    (void)vcpu_index;
    (void)userdata;
    if (!window_open) {
        window_start = insns;
        window_open = 1;
    }
}

static void on_close(unsigned int vcpu_index, void *userdata)
{
    (void)vcpu_index;
    (void)userdata;
    if (window_open) {
        char line[64];
        snprintf(line, sizeof line, "insn-count window %" PRIu64 "\n", insns - window_start);
        qemu_plugin_outs(line);
        window_open = 0;
    }
}

/* mark=A: one instruction both opens and closes. */
static void on_mark(unsigned int vcpu_index, void *userdata)
{
    if (window_open) {
        on_close(vcpu_index, userdata);
    } else {
        on_open(vcpu_index, userdata);
    }
}

static void on_translate(qemu_plugin_id_t id, struct qemu_plugin_tb *tb)
{
    (void)id;
    const size_t n = qemu_plugin_tb_n_insns(tb);
    for (size_t i = 0; i < n; i++) {
        struct qemu_plugin_insn *insn = qemu_plugin_tb_get_insn(tb, i);
        qemu_plugin_register_vcpu_insn_exec_inline(insn, QEMU_PLUGIN_INLINE_ADD_U64, &insns, 1);
        if (profile) {
            const uintptr_t slot = symbol_slot(qemu_plugin_insn_symbol(insn));
            qemu_plugin_register_vcpu_insn_exec_cb(insn, on_insn, QEMU_PLUGIN_CB_NO_REGS, (void *)slot);
        }
        const uint64_t vaddr = qemu_plugin_insn_vaddr(insn);
        const int opens = have_open && (vaddr == open_addr);
        const int closes = have_close && (vaddr == close_addr);
        if (opens || closes) {
            const qemu_plugin_vcpu_udata_cb_t cb = (opens && closes) ? on_mark : (opens ? on_open : on_close);
            qemu_plugin_register_vcpu_insn_exec_cb(insn, cb, QEMU_PLUGIN_CB_NO_REGS, NULL);
        }
    }
}

static void at_exit(qemu_plugin_id_t id, void *userdata)
{
    (void)id;
    (void)userdata;
    char line[256];
    snprintf(line, sizeof line, "insn-count total %" PRIu64 "\n", insns);
    qemu_plugin_outs(line);
    for (size_t i = 0; profile && (i < n_symbols); i++) {
        if (symbol_insns[i] > 0) {
            snprintf(line, sizeof line, "insn-count symbol %s %" PRIu64 "\n", (i == 0) ? "?" : symbol_name[i],
                     symbol_insns[i]);
            qemu_plugin_outs(line);
        }
    }
}

QEMU_PLUGIN_EXPORT int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t *info, int argc, char **argv)
{
    (void)info;
    for (int i = 0; i < argc; i++) {
        if (strncmp(argv[i], "mark=", 5) == 0) {
            open_addr = close_addr = strtoull(argv[i] + 5, NULL, 0) & ~(uint64_t)1; /* Thumb bit */
            have_open = have_close = 1;
        } else if (strncmp(argv[i], "open=", 5) == 0) {
            open_addr = strtoull(argv[i] + 5, NULL, 0) & ~(uint64_t)1;
            have_open = 1;
        } else if (strncmp(argv[i], "close=", 6) == 0) {
            close_addr = strtoull(argv[i] + 6, NULL, 0) & ~(uint64_t)1;
            have_close = 1;
        } else if (strcmp(argv[i], "profile=1") == 0) {
            profile = 1;
        } else {
            fprintf(stderr, "insn_count: unknown argument %s (mark=, open=, close=ADDRESS, profile=1)\n", argv[i]);
            return 1;
        }
    }
    qemu_plugin_register_vcpu_tb_trans_cb(id, on_translate);
    qemu_plugin_register_atexit_cb(id, at_exit, NULL);
    return 0;
}
