/* libFuzzer target: the udp bus's datagram reader (tao_can_recv: recvmsg with MSG_TRUNC, the kernel receive stamp,
 * the frame-shape checks, the accept list) and behind it CAN decode + E2E. The input is
 *   [setup] then datagrams, each [n] [n bytes] (n 0..255, cut at the end of the input)
 * setup bit 0: an accept list of two IDs (SYNC, JOINT_STATE) is set; bit 1: a valid E2E CRC is stamped into
 * every 72-byte datagram that carries a CAN FD frame of len >= 3 (as in can_frames.c).
 * The handle reads from one end of a Unix datagram socket pair instead of the multicast group: the same recvmsg
 * path and datagram semantics (MSG_TRUNC gives the real size), no network. Checks, besides can_check.h: every
 * datagram ends up counted exactly once (a frame, malformed or filtered), and what tao_can_recv returns is a
 * well-formed frame. */
#define _GNU_SOURCE
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "can_check.h"
#include "tao/can_transport.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static int g_pair[2] = {-1, -1}; /* [0] read by the bus handle, [1] written by the harness */

static void open_pair(void) {
  if (socketpair(AF_UNIX, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0, g_pair) != 0) abort();
  const int on = 1;
  (void)setsockopt(g_pair[0], SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof(on)); /* as tao_can_open does */
}

/* A udp bus handle around the pair (what tao_can_udp_open leaves, minus the multicast sockets). */
static void make_bus(tao_can_bus_t *bus) {
  memset(bus, 0, sizeof(*bus));
  bus->fd = g_pair[0];
  bus->tx_fd = -1;
  bus->kind = TAO_CAN_KIND_UDP;
  bus->udp_port = 42001;
  bus->own_port = 40000; /* Unix peers have no port: never taken for our own frames */
  strcpy(bus->name, "fuzz0");
}

static uint64_t bus_counted(const tao_can_bus_t *bus) {
  return bus->stats.rx_frames + bus->stats.rx_malformed + bus->stats.rx_filtered + bus->stats.rx_own;
}

/* Read and decode everything queued. */
static void drain(tao_can_bus_t *bus, tao_e2e_rx_t *rx, uint64_t *n_frames) {
  for (;;) {
    struct canfd_frame f;
    uint64_t t_ns = 0;
    const int rc = tao_can_recv(bus, &f, &t_ns, 0);
    if (rc == TAO_CAN_TIMEOUT) return;
    if (rc != TAO_CAN_OK || !tao_can_len_valid(f.len) || t_ns == 0) abort();
    if (!(f.flags & CANFD_FDF) && f.len > CAN_MAX_DLEN) abort();
    can_decode_checked(rx, &f, n_frames);
  }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  if (g_pair[0] < 0) open_pair();
  if (size < 1) return 0;
  tao_can_bus_t bus;
  make_bus(&bus);
  const uint8_t setup = data[0];
  if (setup & 1u) {
    const tao_can_filter_t accept[2] = {{G1_ARM_SYNC_FRAME_ID, CAN_SFF_MASK}, {G1_ARM_JOINT_STATE_FRAME_ID, CAN_SFF_MASK}};
    if (tao_can_set_filters(&bus, accept, 2) != TAO_CAN_OK) abort();
  }
  tao_e2e_rx_t rx;
  tao_e2e_rx_init(&rx);
  uint64_t n_frames = 0, n_datagrams = 0;
  size_t pos = 1;
  while (pos < size) {
    size_t n = data[pos++];
    if (n > size - pos) n = size - pos;
    uint8_t dgram[256];
    memcpy(dgram, data + pos, n);
    pos += n;
    if ((setup & 2u) && n == CANFD_MTU) {
      struct canfd_frame f;
      memcpy(&f, dgram, sizeof f);
      if (f.len >= 3 && f.len <= CANFD_MAX_DLEN) {
        const uint16_t crc = tao_e2e_crc(f.can_id & CAN_SFF_MASK, f.data, f.len);
        f.data[0] = (uint8_t)(crc & 0xFFu);
        f.data[1] = (uint8_t)(crc >> 8);
        memcpy(dgram, &f, sizeof f);
      }
    }
    if (send(g_pair[1], dgram, n, 0) != (ssize_t)n) abort(); /* one datagram in flight: never full */
    n_datagrams++;
    drain(&bus, &rx, &n_frames);
    if (bus_counted(&bus) != n_datagrams) abort();
  }
  return 0;
}
