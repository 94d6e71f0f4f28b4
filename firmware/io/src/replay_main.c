/* tao_replay — run the control core offline from a firmware record log and compare every output bit for bit.
 *
 *   tao_replay LOG [--quiet]
 *
 * The log's meta record carries the configuration text the firmware ran with; every TAO_REC_INPUT (the sensor
 * input of one arm at one cycle), TAO_REC_CHUNK (a chunk and the cycle that consumed it) and TAO_REC_GAINS (an
 * online gain change and its cycle) is turned into the core's input by fw_input_from_rec() — the same function the live firmware uses — and the core's output is
 * compared byte for byte with the recorded TAO_REC_OUTPUT. Exit 0: bit-exact; 3: divergence (the first one is
 * printed as cycle, arm, field, recorded and replayed values); 1: unusable log or config. */
#define _GNU_SOURCE
#include <inttypes.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "tao/io_config.h"
#include "tao/io_loop.h"
#include "tao/io_replay.h"
#include "tao/io_replay_fields.h"

static int write_temp_config(const char *text, char *path, size_t n) {
  snprintf(path, n, "/tmp/tao_replay_config_XXXXXX.toml");
  int fd = mkstemps(path, 5);
  if (fd < 0) return -1;
  size_t len = strlen(text);
  ssize_t w = write(fd, text, len);
  close(fd);
  return w == (ssize_t)len ? 0 : -1;
}

/* The core's output only grows at its end (fields are appended, never inserted or reordered), so the record of an
 * older binary is the leading part of today's output: it is compared over the bytes it recorded. The input grows
 * the same way: an older record has no values for the appended fields, which fw_input_from_rec() leaves 0 (no
 * gripper feedback, so the gripper stream never starts and nothing of it enters the compared bytes). These are the
 * sizes this binary reads; every other size is refused. */
#define TAO_OUTPUT_SIZE_E8AA67C (offsetof(tao_core_output_t, tel) + offsetof(tao_core_telemetry_t, T_tool))
#define TAO_OUTPUT_SIZE_A69F2C8 (offsetof(tao_core_output_t, tel) + offsetof(tao_core_telemetry_t, gains_result))
_Static_assert(TAO_OUTPUT_SIZE_E8AA67C == 640, "tao_core_output_t changed before tel.T_tool: old records cannot be read");
_Static_assert(TAO_OUTPUT_SIZE_A69F2C8 == 736, "tao_core_output_t changed before tel.gains_result: old records cannot be read");
static const size_t kOutputSizes[] = {
    TAO_OUTPUT_SIZE_E8AA67C,   /* up to e8aa67c: before tel.T_tool */
    TAO_OUTPUT_SIZE_A69F2C8,   /* up to a69f2c8: before tel.gains_* (online gain changes), the robot's faults
                                * (fault_count_ext, robot, robot_stopped) and the gripper stream */
    sizeof(tao_core_output_t), /* today */
};
/* The input is not recorded as bytes (tao.rec_input_t is): its size only tells the core's generation. 256 = up to
 * a69f2c8, before input.robot (decoded from rec_input_t.joint_status, io_cycle.c) and input.gains (an older record
 * carries no gain changes). */
static const size_t kInputSizes[] = {256, sizeof(tao_core_input_t)}; /* and the gripper feedback */

static int layout_known(int32_t size, const size_t *sizes, size_t n) {
  for (size_t i = 0; i < n; ++i)
    if (size >= 0 && (size_t)size == sizes[i]) return 1;
  return 0;
}

int main(int argc, char **argv) {
  if (argc < 2 || !strcmp(argv[1], "--help") || !strcmp(argv[1], "-h")) {
    printf("usage: tao_replay LOG [--quiet]\n"
           "Replays a tao_firmware record log (--log) through the control core and compares every output bit\n"
           "for bit. Exit 0 bit-exact, 3 first divergence printed, 1 unusable log.\n");
    return argc < 2 ? 1 : 0;
  }
  int quiet = argc > 2 && !strcmp(argv[2], "--quiet");
  io_rec_meta_t meta;
  char err[512];
  io_replay_reader_t *rd = io_replay_open(argv[1], &meta, err, sizeof err);
  if (!rd) {
    fprintf(stderr, "tao_replay: %s\n", err);
    return 1;
  }
  if (!layout_known(meta.output_size, kOutputSizes, sizeof kOutputSizes / sizeof kOutputSizes[0]) ||
      !layout_known(meta.input_size, kInputSizes, sizeof kInputSizes / sizeof kInputSizes[0])) {
    fprintf(stderr, "tao_replay: the log was recorded by a core with other struct sizes (in %d out %d, here %zu %zu): "
            "replay with the binary of the recording (%s)\n", meta.input_size, meta.output_size,
            sizeof(tao_core_input_t), sizeof(tao_core_output_t), meta.firmware_version);
    io_replay_close(rd, &meta);
    return 1;
  }
  char cfg_path[64];
  if (write_temp_config(meta.config_text, cfg_path, sizeof cfg_path) != 0) {
    fprintf(stderr, "tao_replay: cannot write the recorded config to a temporary file\n");
    io_replay_close(rd, &meta);
    return 1;
  }
  static tao_core_t core[IO_NARMS];
  static tao_core_params_t params[IO_NARMS];
  int arm_index[IO_NARMS] = {-1, -1}; /* tao_arm_t -> core index */
  for (int a = 0; a < meta.narms; ++a) {
    if (io_config_load_arm(cfg_path, meta.arms[a], &params[a], err, sizeof err) != 0 ||
        tao_core_init(&core[a], &params[a], err, sizeof err) != 0) {
      fprintf(stderr, "tao_replay: recorded config: %s\n", err);
      unlink(cfg_path);
      io_replay_close(rd, &meta);
      return 1;
    }
    arm_index[meta.arms[a]] = a;
  }
  unlink(cfg_path);

  static io_rec_input_t in[IO_NARMS];
  static io_rec_chunk_t ch;
  static io_rec_gains_t rg;
  static tao_core_gains_t gains[IO_NARMS]; /* the gain change each arm's next output consumed */
  static io_rec_output_t rec;
  static io_chunk_t chunk[IO_NARMS]; /* the chunk each arm's next output consumed */
  static tao_core_output_t out;
  int have_in[IO_NARMS] = {0, 0}, have_chunk[IO_NARMS] = {0, 0}, have_gains[IO_NARMS] = {0, 0};
  int64_t t_in[IO_NARMS] = {0, 0};
  int64_t utime = 0, outputs = 0, chunks = 0, gain_changes = 0;
  int rc = 0;
  for (;;) {
    io_rec_input_t tmp_in;
    io_rec_kind_t k = io_replay_next(rd, &utime, &tmp_in, &ch, &rg, &rec);
    if (k == IO_REC_END) break;
    if (k == IO_REC_ERROR) {
      fprintf(stderr, "tao_replay: undecodable record entry after %" PRId64 " outputs\n", outputs);
      rc = 1;
      break;
    }
    if (k == IO_REC_INPUT) {
      int a = tmp_in.arm >= 0 && tmp_in.arm < IO_NARMS ? arm_index[tmp_in.arm] : -1;
      if (a < 0) continue;
      in[a] = tmp_in;
      t_in[a] = utime;
      have_in[a] = 1;
      have_chunk[a] = have_gains[a] = 0;
    } else if (k == IO_REC_CHUNK) {
      int a = ch.chunk.arm >= 0 && ch.chunk.arm < IO_NARMS ? arm_index[ch.chunk.arm] : -1;
      if (a < 0) continue;
      chunk[a] = ch.chunk;
      have_chunk[a] = 1;
      chunks++;
    } else if (k == IO_REC_GAINS) {
      int a = rg.gains.arm >= 0 && rg.gains.arm < IO_NARMS ? arm_index[rg.gains.arm] : -1;
      if (a < 0) continue;
      fw_gains_to_core(&rg.gains, &gains[a]);
      have_gains[a] = 1;
      gain_changes++;
    } else if (k == IO_REC_OUTPUT) {
      int a = rec.head.arm >= 0 && rec.head.arm < IO_NARMS ? arm_index[rec.head.arm] : -1;
      if (a < 0 || !have_in[a] || in[a].cycle != rec.head.cycle) {
        fprintf(stderr, "tao_replay: output of cycle %" PRId64 " without its input\n", rec.head.cycle);
        rc = 1;
        break;
      }
      tao_core_input_t ci;
      fw_input_from_rec(&in[a], t_in[a], have_chunk[a] ? &chunk[a].chunk : NULL, have_gains[a] ? &gains[a] : NULL,
                        &ci);
      tao_core_step(&core[a], &ci, &out);
      have_in[a] = have_chunk[a] = have_gains[a] = 0;
      outputs++;
      const size_t n = (size_t)meta.output_size;
      if (rec.raw_size != meta.output_size || memcmp(rec.raw, &out, n) != 0) {
        char field[96], va[64], vb[64];
        io_replay_describe_diff(rec.raw, (const unsigned char *)&out, n, field, sizeof field, va, vb, sizeof va);
        printf("DIVERGENCE at cycle %" PRId64 " arm %s: field %s: recorded %s, replayed %s\n", rec.head.cycle,
               io_arm_name[rec.head.arm], field, va, vb);
        rc = 3;
        break;
      }
    }
  }
  if (rc == 0) {
    printf("bit-exact: %" PRId64 " outputs (%d arm(s)), %" PRId64 " chunks, %" PRId64 " gain changes replayed from %s "
           "(%s run, firmware %s)", outputs, meta.narms, chunks, gain_changes, argv[1],
           meta.rt_mode ? "real-time" : "lockstep", meta.firmware_version);
    if ((size_t)meta.output_size < sizeof out)
      printf("; the output compared over the %d bytes recorded, of %zu", meta.output_size, sizeof out);
    printf("\n");
  }
  else if (!quiet && rc == 3)
    printf("after %" PRId64 " bit-exact outputs\n", outputs - 1);
  io_replay_close(rd, &meta);
  return rc;
}
