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
  if (meta.output_size != (int32_t)sizeof(tao_core_output_t) || meta.input_size != (int32_t)sizeof(tao_core_input_t)) {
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
  static tao_core_gains_t core_gains[IO_NARMS];
  static io_rec_output_t rec;
  static tao_chunk_t core_chunk[IO_NARMS];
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
      fw_chunk_to_core(&ch.chunk, &core_chunk[a]);
      have_chunk[a] = 1;
      chunks++;
    } else if (k == IO_REC_GAINS) {
      int a = rg.gains.arm >= 0 && rg.gains.arm < IO_NARMS ? arm_index[rg.gains.arm] : -1;
      if (a < 0) continue;
      fw_gains_to_core(&rg.gains, &core_gains[a]);
      have_gains[a] = 1;
      gain_changes++;
    } else if (k == IO_REC_OUTPUT) {
      int a = rec.arm >= 0 && rec.arm < IO_NARMS ? arm_index[rec.arm] : -1;
      if (a < 0 || !have_in[a] || in[a].cycle != rec.cycle) {
        fprintf(stderr, "tao_replay: output of cycle %" PRId64 " without its input\n", rec.cycle);
        rc = 1;
        break;
      }
      tao_core_input_t ci;
      fw_input_from_rec(&in[a], t_in[a], have_chunk[a] ? &core_chunk[a] : NULL,
                        have_gains[a] ? &core_gains[a] : NULL, &ci);
      tao_core_step(&core[a], &ci, &out);
      have_in[a] = have_chunk[a] = have_gains[a] = 0;
      outputs++;
      if (rec.raw_size != (int32_t)sizeof out || memcmp(rec.raw, &out, sizeof out) != 0) {
        char field[96], va[64], vb[64];
        io_replay_describe_diff(rec.raw, (const unsigned char *)&out, sizeof out, field, sizeof field, va, vb,
                                sizeof va);
        printf("DIVERGENCE at cycle %" PRId64 " arm %s: field %s: recorded %s, replayed %s\n", rec.cycle,
               io_arm_name[rec.arm], field, va, vb);
        rc = 3;
        break;
      }
    }
  }
  if (rc == 0)
    printf("bit-exact: %" PRId64 " outputs (%d arm(s)), %" PRId64 " chunks, %" PRId64 " gain changes replayed from %s "
           "(%s run, firmware %s)\n", outputs, meta.narms, chunks, gain_changes, argv[1],
           meta.rt_mode ? "real-time" : "lockstep", meta.firmware_version);
  else if (!quiet && rc == 3)
    printf("after %" PRId64 " bit-exact outputs\n", outputs - 1);
  io_replay_close(rd, &meta);
  return rc;
}
