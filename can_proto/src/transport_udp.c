/* udp transport: CAN FD frames (struct canfd_frame bytes) over IPv4 multicast that never leaves loopback.
 * One group per bus; every node has its own send socket, so its source port identifies its frames and the
 * node can skip them on receive (CAN without RECV_OWN_MSGS). */
#define _GNU_SOURCE
#include <arpa/inet.h>
#include <errno.h>
#include <linux/filter.h>
#include <netinet/in.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "transport_internal.h"

#define TAO_UDP_GROUP_BASE 0xEFFF4300u /* 239.255.67.0: administratively scoped, next to LCM's 239.255.76.67 */
#define TAO_UDP_PORT_BASE 42000u

/* Group index G of a bus name: trailing number + 1 (vcan0 -> 1), else a stable hash in 101..250. */
static unsigned group_index(const char *name) {
  const size_t len = strlen(name);
  size_t d = len;
  while (d > 0 && name[d - 1] >= '0' && name[d - 1] <= '9') d--;
  if (d < len && len - d <= 2) {
    unsigned n = 0;
    for (size_t i = d; i < len; ++i) n = n * 10u + (unsigned)(name[i] - '0');
    return n + 1u; /* 1..100 */
  }
  uint32_t h = 2166136261u; /* FNV-1a */
  for (size_t i = 0; i < len; ++i) {
    h ^= (uint8_t)name[i];
    h *= 16777619u;
  }
  return 101u + h % 150u;
}

static int parse_group_port(const char *s, uint32_t *group, uint16_t *port) {
  unsigned a, b, c, d, p;
  char tail;
  if (sscanf(s, "%u.%u.%u.%u:%u%c", &a, &b, &c, &d, &p, &tail) != 5) return 0;
  if (a != 239u || b != 255u || c > 255u || d > 255u || p == 0u || p > 65535u) return 0; /* 239.255/16 only */
  *group = (a << 24) | (b << 16) | (c << 8) | d;
  *port = (uint16_t)p;
  return 1;
}

static int fail(tao_can_bus_t *bus) {
  bus->last_errno = errno;
  return TAO_CAN_EIO;
}

int tao_can_udp_open(tao_can_bus_t *bus, const char *name, const char *group_port) {
  bus->kind = TAO_CAN_KIND_UDP;
  if (group_port) {
    if (!parse_group_port(group_port, &bus->udp_group, &bus->udp_port)) return TAO_CAN_EINVAL;
  } else {
    const unsigned g = group_index(name);
    bus->udp_group = TAO_UDP_GROUP_BASE + g;
    bus->udp_port = (uint16_t)(TAO_UDP_PORT_BASE + g);
  }
  struct in_addr lo = {.s_addr = htonl(INADDR_LOOPBACK)};
  struct sockaddr_in group = {.sin_family = AF_INET, .sin_port = htons(bus->udp_port),
                              .sin_addr = {.s_addr = htonl(bus->udp_group)}};

  /* Receive socket: bound to the group itself and IP_MULTICAST_ALL off, so it sees this bus only. */
  bus->fd = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (bus->fd < 0) return fail(bus);
  const int on = 1, off = 0;
  const int rcvbuf = 1 << 20; /* ~14000 frames: a 1 kHz reader may stall a few seconds without loss */
  if (setsockopt(bus->fd, SOL_SOCKET, SO_REUSEADDR, &on, sizeof(on)) != 0) return fail(bus);
  if (setsockopt(bus->fd, IPPROTO_IP, IP_MULTICAST_ALL, &off, sizeof(off)) != 0) return fail(bus);
  (void)setsockopt(bus->fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof(rcvbuf)); /* best effort: capped by rmem_max */
  if (bind(bus->fd, (const struct sockaddr *)&group, sizeof(group)) != 0) return fail(bus);
  struct ip_mreq mreq = {.imr_multiaddr = group.sin_addr, .imr_interface = lo};
  if (setsockopt(bus->fd, IPPROTO_IP, IP_ADD_MEMBERSHIP, &mreq, sizeof(mreq)) != 0) return fail(bus);

  /* Send socket: loopback interface, ttl 0 (never forwarded), loop on (the other nodes are on this host). */
  bus->tx_fd = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (bus->tx_fd < 0) return fail(bus);
  const unsigned char ttl = 0, loop = 1;
  if (setsockopt(bus->tx_fd, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof(ttl)) != 0) return fail(bus);
  if (setsockopt(bus->tx_fd, IPPROTO_IP, IP_MULTICAST_LOOP, &loop, sizeof(loop)) != 0) return fail(bus);
  if (setsockopt(bus->tx_fd, IPPROTO_IP, IP_MULTICAST_IF, &lo, sizeof(lo)) != 0) return fail(bus);
  struct sockaddr_in src = {.sin_family = AF_INET, .sin_port = 0, .sin_addr = lo};
  if (bind(bus->tx_fd, (const struct sockaddr *)&src, sizeof(src)) != 0) return fail(bus);
  if (connect(bus->tx_fd, (const struct sockaddr *)&group, sizeof(group)) != 0) return fail(bus);
  socklen_t sl = sizeof(src);
  if (getsockname(bus->tx_fd, (struct sockaddr *)&src, &sl) != 0) return fail(bus);
  bus->own_port = ntohs(src.sin_port);
  return TAO_CAN_OK;
}

int tao_can_udp_drop_own_in_kernel(tao_can_bus_t *bus) {
  /* Classic BPF on the receive socket: a UDP socket's filter sees the datagram from its UDP header (the IP
   * header at SKF_NET_OFF). Our own frames (127.0.0.1, our send socket's port) are dropped before they are
   * queued: a node that just sent does not wake up or spend a recvfrom on its own frame. */
  struct sock_filter code[] = {
      BPF_STMT(BPF_LD | BPF_W | BPF_ABS, (uint32_t)SKF_NET_OFF + 12u), /* IPv4 source address */
      BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, INADDR_LOOPBACK, 0, 3),
      BPF_STMT(BPF_LD | BPF_H | BPF_ABS, 0), /* UDP source port */
      BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, bus->own_port, 0, 1),
      BPF_STMT(BPF_RET | BPF_K, 0),          /* own: drop */
      BPF_STMT(BPF_RET | BPF_K, 0xFFFFFFFFu) /* any other node: the whole datagram */
  };
  struct sock_fprog prog = {.len = (unsigned short)(sizeof(code) / sizeof(code[0])), .filter = code};
  bus->udp_own_in_kernel = setsockopt(bus->fd, SOL_SOCKET, SO_ATTACH_FILTER, &prog, sizeof(prog)) == 0;
  return bus->udp_own_in_kernel;
}

int tao_can_udp_read(tao_can_bus_t *bus, struct canfd_frame *f, ssize_t *n, uint64_t *stamp_ns) {
  struct sockaddr_in from;
  socklen_t fl = sizeof(from);
  /* MSG_TRUNC: the real datagram size comes back, so an oversized datagram is seen as malformed. */
  *n = tao_can_recv_stamped(bus->fd, f, sizeof(*f), MSG_TRUNC, &from, &fl, stamp_ns);
  if (*n < 0) return 1;
  /* Without the kernel filter (SO_ATTACH_FILTER refused) our own frames arrive here: dropped and counted. */
  const int own = fl >= sizeof(from) && from.sin_addr.s_addr == htonl(INADDR_LOOPBACK) &&
                  ntohs(from.sin_port) == bus->own_port;
  if (own && !bus->recv_own) {
    bus->stats.rx_own++;
    return 0;
  }
  return 1;
}
