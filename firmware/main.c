/* tao_firmware — the TAO-Force arm controller: the control core at 1 kHz between the arm's CAN FD bus and the
 * policy's LCM chunks. See `tao_firmware --help`. */
#define _GNU_SOURCE
#include <getopt.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tao/io_loop.h"

static volatile int g_stop = 0;
static volatile int g_signal = 0;
static void on_signal(int sig) {
  g_signal = sig;
  g_stop = 1;
}

static void usage(FILE *f) {
  fprintf(f,
          "usage: tao_firmware --config FILE [options]\n"
          "\n"
          "The TAO-Force controller for one or two AgiBot G1 arms. Every cycle it reads joint state and the wrist\n"
          "F/T wrench from the arm's CAN FD bus, steps the control core (firmware/core: F/T compensation, reference\n"
          "processing, contact gate, admittance + IK, safety), and sends the joint command back. Chunks from the\n"
          "policy arrive over LCM (TAO_CHUNK_RIGHT/LEFT); the robot state goes out at 30 Hz (TAO_STATE_<ARM>),\n"
          "telemetry at up to 1 kHz (TAO_TELEMETRY_<ARM>), events (TAO_EVENT) and I/O health (TAO_IO_STATS).\n"
          "\n"
          "Modes\n"
          "  --lockstep            (default) the robot/emulator is the clock: one core step per SYNC frame.\n"
          "                        With --sync-policy (default) simulated time also waits for the policy: every\n"
          "                        6th state asks for a chunk, which enters the core --policy-latency-ms later.\n"
          "                        Same emulator seed -> bit-identical runs.\n"
          "  --realtime            own 1 kHz clock with absolute deadlines (clock_nanosleep TIMER_ABSTIME),\n"
          "                        SCHED_FIFO + mlockall when permitted (else it says so and runs anyway).\n"
          "\n"
          "Options\n"
          "  --config FILE         core configuration (TOML, validated; e.g. config/default.toml)  [required]\n"
          "  --arms right|left|both  which arms to control (default right)\n"
          "  --can SPEC            bus of the right arm: auto:vcan0 (default; socketcan if vcan0 exists, else udp),\n"
          "                        socketcan:vcan0, udp:vcan0 (multicast on loopback only)\n"
          "  --can-left SPEC       bus of the left arm (default auto:vcan1)\n"
          "  --lcm URL             LCM URL (default udpm://239.255.76.67:7667?ttl=0)\n"
          "  --log FILE            record every input that enters the core, the cycle it was consumed at, and\n"
          "                        every output, to an LCM event log (lcm-logplayer, lcm-spy, tools/replay.py)\n"
          "  --cycles N            stop after N cycles (default: run until SIGINT/SIGTERM)\n"
          "  --telemetry-decimation N  telemetry every N-th cycle (default 1 = 1 kHz; 0 = off)\n"
          "  --telemetry-batch N   telemetry samples per TAO_TELEMETRY_<ARM> message, 1..64 (default 10:\n"
          "                        every sample, in a tenth of the datagrams)\n"
          "  --no-sync-policy      lockstep without waiting for chunks (they enter when they arrive)\n"
          "  --policy-latency-ms N lockstep sync: simulated inference latency (default 50)\n"
          "  --chunk-wait-ms N     lockstep sync: stop waiting for a silent policy after N ms (default 500)\n"
          "  --sync-timeout-ms N   lockstep: no SYNC for N ms is bus silence; the core then runs on without fresh\n"
          "                        feedback and faults (FEEDBACK_LOST) after its feedback_timeout_s (default 250)\n"
          "  --feedback-timeout-ms N  lockstep: joint state + wrench of cycle k must follow SYNC(k) within N ms,\n"
          "                        else the cycle runs on the previous feedback, said (WARN) and counted\n"
          "                        (default 100; slow VMs need more)\n"
          "  --rt-priority N       real time: SCHED_FIFO priority of the loop, 0 = don't ask (default 80); with it\n"
          "                        mlockall\n"
          "  --cpu-latency-us N    while running, ask that idle CPUs wake within N us (/dev/cpu_dma_latency, as\n"
          "                        cyclictest does; a VM's idle vCPU then polls instead of halting); -1 = don't\n"
          "                        ask (default 0; needs root, else it runs without)\n"
          "  --io-priority N       real time: SCHED_FIFO priority of the LCM receive/publish threads, below the\n"
          "                        loop's and the emulator's; 0 = SCHED_OTHER (default 60)\n"
          "  --no-rezero           don't re-capture the F/T bias on the first cycle\n"
          "  --quiet               no event lines on stderr\n"
          "  --help                this text\n"
          "\n"
          "Stopping: SIGINT/SIGTERM command HOLD at the last command on every bus, publish a STOP event, flush\n"
          "the log and exit 0. Exit 1: bad arguments/config, 2: I/O could not be opened.\n");
}

static char *read_file(const char *path) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  char *s = (char *)malloc((size_t)n + 1);
  if (s && fread(s, 1, (size_t)n, f) != (size_t)n) {
    free(s);
    s = NULL;
  }
  if (s) s[n] = 0;
  fclose(f);
  return s;
}

int main(int argc, char **argv) {
  fw_options_t o;
  fw_options_default(&o);
  enum { O_ARMS = 256, O_CAN, O_CANL, O_LCM, O_LOG, O_CYC, O_TDEC, O_TBATCH, O_NOSYNC, O_LAT, O_WAIT, O_SYNCTO, O_PRIO,
         O_NOREZ, O_RT, O_LS, O_QUIET, O_CONFIG, O_FBTO, O_IOPRIO, O_CPULAT };
  static const struct option longopts[] = {
      {"config", required_argument, 0, O_CONFIG}, {"arms", required_argument, 0, O_ARMS},
      {"can", required_argument, 0, O_CAN}, {"can-left", required_argument, 0, O_CANL},
      {"lcm", required_argument, 0, O_LCM}, {"log", required_argument, 0, O_LOG},
      {"cycles", required_argument, 0, O_CYC}, {"telemetry-decimation", required_argument, 0, O_TDEC},
      {"telemetry-batch", required_argument, 0, O_TBATCH},
      {"no-sync-policy", no_argument, 0, O_NOSYNC}, {"policy-latency-ms", required_argument, 0, O_LAT},
      {"chunk-wait-ms", required_argument, 0, O_WAIT}, {"sync-timeout-ms", required_argument, 0, O_SYNCTO},
      {"rt-priority", required_argument, 0, O_PRIO}, {"io-priority", required_argument, 0, O_IOPRIO},
      {"cpu-latency-us", required_argument, 0, O_CPULAT},
      {"feedback-timeout-ms", required_argument, 0, O_FBTO}, {"no-rezero", no_argument, 0, O_NOREZ},
      {"realtime", no_argument, 0, O_RT}, {"lockstep", no_argument, 0, O_LS}, {"quiet", no_argument, 0, O_QUIET},
      {"help", no_argument, 0, 'h'}, {0, 0, 0, 0}};
  const char *can_right = o.can[0], *can_left = o.can[1];
  int c;
  while ((c = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
    switch (c) {
      case O_CONFIG: o.config_path = optarg; break;
      case O_ARMS:
        if (!strcmp(optarg, "right")) { o.narms = 1; o.arms[0] = TAO_ARM_RIGHT; }
        else if (!strcmp(optarg, "left")) { o.narms = 1; o.arms[0] = TAO_ARM_LEFT; }
        else if (!strcmp(optarg, "both")) { o.narms = 2; o.arms[0] = TAO_ARM_RIGHT; o.arms[1] = TAO_ARM_LEFT; }
        else { fprintf(stderr, "tao_firmware: --arms %s: right, left or both\n", optarg); return 1; }
        break;
      case O_CAN: can_right = optarg; break;
      case O_CANL: can_left = optarg; break;
      case O_LCM: o.lcm_url = optarg; break;
      case O_LOG: o.log_path = optarg; break;
      case O_CYC: o.max_cycles = atoll(optarg); break;
      case O_TDEC: o.telemetry_decimation = atoi(optarg); break;
      case O_TBATCH: o.telemetry_batch = atoi(optarg); break;
      case O_NOSYNC: o.sync_policy = 0; break;
      case O_LAT: o.policy_latency_cycles = atoi(optarg); break;
      case O_WAIT: o.chunk_wait_us = atoll(optarg) * 1000; break;
      case O_SYNCTO: o.sync_timeout_us = atoll(optarg) * 1000; break;
      case O_FBTO: o.feedback_timeout_us = atoll(optarg) * 1000; break;
      case O_PRIO: o.rt_priority = atoi(optarg); break;
      case O_IOPRIO: o.io_priority = atoi(optarg); break;
      case O_CPULAT: o.cpu_latency_us = atoi(optarg); break;
      case O_NOREZ: o.rezero_at_start = 0; break;
      case O_RT: o.lockstep = 0; break;
      case O_LS: o.lockstep = 1; break;
      case O_QUIET: o.quiet = 1; break;
      case 'h': usage(stdout); return 0;
      default: usage(stderr); return 1;
    }
  }
  if (!o.config_path) {
    fprintf(stderr, "tao_firmware: --config FILE is required (e.g. --config config/default.toml); see --help\n");
    return 1;
  }
  if (o.telemetry_batch < 1 || o.telemetry_batch > IO_TELEMETRY_BATCH_MAX) {
    fprintf(stderr, "tao_firmware: --telemetry-batch %d: 1..%d\n", o.telemetry_batch, IO_TELEMETRY_BATCH_MAX);
    return 1;
  }
  if (o.telemetry_decimation < 0 || o.policy_latency_cycles < 0 || o.max_cycles < 0) {
    fprintf(stderr, "tao_firmware: negative --telemetry-decimation/--policy-latency-ms/--cycles\n");
    return 1;
  }
  for (int a = 0; a < o.narms; ++a) o.can[a] = o.arms[a] == TAO_ARM_LEFT ? can_left : can_right;
  char *config_text = read_file(o.config_path);
  if (!config_text) {
    fprintf(stderr, "tao_firmware: cannot read --config %s\n", o.config_path);
    return 1;
  }
  o.config_text = config_text;

  static fw_t fw; /* large (two cores, rings): static storage, set up before the loop starts */
  char msg[512];
  if (fw_init(&fw, &o, msg, sizeof msg) != 0) {
    fprintf(stderr, "tao_firmware: %s\n", msg);
    fw_shutdown(&fw, "init failed");
    free(config_text);
    return 2;
  }
  struct sigaction sa;
  memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, NULL);
  sigaction(SIGTERM, &sa, NULL);
  if (!o.quiet)
    fprintf(stderr, "[tao_firmware] %s, %d arm(s), bus %s, log %s\n", o.lockstep ? "lockstep" : "real time", o.narms,
            fw.bus[0].describe, o.log_path ? o.log_path : "(none)");
  fw_run(&fw, &g_stop);
  fw_shutdown(&fw, g_signal == SIGINT ? "SIGINT" : g_signal == SIGTERM ? "SIGTERM" : "cycles done");
  free(config_text);
  return 0;
}
