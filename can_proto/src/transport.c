/* Transport front end: bus spec parsing, the auto choice, filters, send/recv common to both back ends. */
#define _GNU_SOURCE
#include <errno.h>
#include <linux/can/raw.h>
#include <netinet/in.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "transport_internal.h"

static const unsigned char kFdLen[16] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};

int tao_can_len_valid(unsigned len) {
  for (unsigned d = 0; d < 16; ++d) {
    if (kFdLen[d] == len) return 1;
  }
  return 0;
}
unsigned tao_can_dlc_to_len(unsigned dlc) { return kFdLen[dlc & 0xFu]; }
unsigned tao_can_len_to_dlc(unsigned len) {
  for (unsigned d = 0; d < 16; ++d) {
    if (kFdLen[d] >= len) return d;
  }
  return 15;
}

uint64_t tao_can_now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (uint64_t)ts.tv_sec * 1000000000ull + (uint64_t)ts.tv_nsec;
}

/* The kernel's receive stamp of one message (SO_TIMESTAMPNS: CLOCK_REALTIME) on CLOCK_MONOTONIC, moved by the
 * clocks' offset at (now_rt, now_mono); 0 when the message carries none. */
static uint64_t mono_stamp(struct msghdr *msg, const struct timespec *now_rt, int64_t now_mono) {
  for (struct cmsghdr *c = CMSG_FIRSTHDR(msg); c; c = CMSG_NXTHDR(msg, c)) {
    if (c->cmsg_level != SOL_SOCKET || c->cmsg_type != SCM_TIMESTAMPNS) continue;
    struct timespec rt;
    memcpy(&rt, CMSG_DATA(c), sizeof rt);
    const int64_t age = ((int64_t)now_rt->tv_sec - (int64_t)rt.tv_sec) * 1000000000LL + (now_rt->tv_nsec - rt.tv_nsec);
    if (age >= 0 && age < now_mono) return (uint64_t)(now_mono - age);
  }
  return 0;
}

/* What is queued in the socket, up to TAO_CAN_RXQ frames, into the handle's queue with one recvmmsg that never
 * waits. Returns how many (> 0), 0 when none was queued, < 0 on a socket error (errno). */
static int fill_rxq(tao_can_bus_t *bus) {
  const int udp = bus->kind == TAO_CAN_KIND_UDP;
  struct mmsghdr mm[TAO_CAN_RXQ];
  struct iovec iov[TAO_CAN_RXQ];
  struct sockaddr_in from[TAO_CAN_RXQ];
  union {
    char buf[CMSG_SPACE(sizeof(struct timespec))];
    struct cmsghdr align;
  } ctl[TAO_CAN_RXQ];
  memset(mm, 0, sizeof mm);
  for (unsigned i = 0; i < TAO_CAN_RXQ; ++i) {
    iov[i].iov_base = &bus->rxq[i].frame;
    iov[i].iov_len = sizeof(struct canfd_frame);
    mm[i].msg_hdr.msg_name = udp ? &from[i] : NULL;
    mm[i].msg_hdr.msg_namelen = udp ? sizeof from[i] : 0;
    mm[i].msg_hdr.msg_iov = &iov[i];
    mm[i].msg_hdr.msg_iovlen = 1;
    mm[i].msg_hdr.msg_control = ctl[i].buf;
    mm[i].msg_hdr.msg_controllen = sizeof ctl[i].buf;
  }
  bus->rxq_head = bus->rxq_len = 0;
  /* MSG_TRUNC (udp): each datagram's real size comes back, so an oversized one is seen as malformed. */
  const int n = recvmmsg(bus->fd, mm, TAO_CAN_RXQ, MSG_DONTWAIT | (udp ? MSG_TRUNC : 0), NULL);
  if (n < 0) return (errno == EAGAIN || errno == EWOULDBLOCK) ? 0 : -1;
  struct timespec now_rt, now_mono;
  clock_gettime(CLOCK_REALTIME, &now_rt);
  clock_gettime(CLOCK_MONOTONIC, &now_mono);
  const int64_t mono = (int64_t)now_mono.tv_sec * 1000000000LL + now_mono.tv_nsec;
  for (int i = 0; i < n; ++i) {
    const size_t got = mm[i].msg_len;
    if (got < sizeof(struct canfd_frame)) memset((uint8_t *)&bus->rxq[i].frame + got, 0, sizeof(struct canfd_frame) - got);
    bus->rxq[i].size = got > INT32_MAX ? INT32_MAX : (int32_t)got;
    bus->rxq[i].stamp_ns = mono_stamp(&mm[i].msg_hdr, &now_rt, mono);
    bus->rxq[i].own = udp && !bus->recv_own && tao_can_udp_is_own(bus, &from[i], mm[i].msg_hdr.msg_namelen);
  }
  bus->rxq_len = (unsigned)n;
  return n;
}

static void reset(tao_can_bus_t *bus) {
  memset(bus, 0, sizeof(*bus));
  bus->fd = -1;
  bus->tx_fd = -1;
}

int tao_can_open(tao_can_bus_t *bus, const char *spec, const tao_can_opts_t *opts) {
  if (!bus) return TAO_CAN_EINVAL;
  reset(bus);
  if (!spec || !*spec) return TAO_CAN_EINVAL;
  char kind[16] = "auto";
  const char *rest = spec;
  const char *colon = strchr(spec, ':');
  const char *at = strchr(spec, '@');
  if (colon && (!at || colon < at)) {
    const size_t n = (size_t)(colon - spec);
    if (n == 0 || n >= sizeof(kind)) return TAO_CAN_EINVAL;
    memcpy(kind, spec, n);
    kind[n] = '\0';
    rest = colon + 1;
  }
  char name[TAO_CAN_NAME_MAX];
  const char *group_port = strchr(rest, '@');
  const size_t name_len = group_port ? (size_t)(group_port - rest) : strlen(rest);
  if (name_len == 0 || name_len >= sizeof(name)) return TAO_CAN_EINVAL;
  memcpy(name, rest, name_len);
  name[name_len] = '\0';
  for (size_t i = 0; i < name_len; ++i) {
    const char c = name[i];
    if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-' || c == '.')) {
      return TAO_CAN_EINVAL;
    }
  }
  if (group_port) group_port++;

  int rc;
  if (strcmp(kind, "socketcan") == 0) {
    if (group_port) return TAO_CAN_EINVAL;
    rc = tao_can_socketcan_open(bus, name);
  } else if (strcmp(kind, "udp") == 0) {
    rc = tao_can_udp_open(bus, name, group_port);
  } else if (strcmp(kind, "auto") == 0) {
    rc = (!group_port && tao_can_socketcan_available(name)) ? tao_can_socketcan_open(bus, name)
                                                             : tao_can_udp_open(bus, name, group_port);
  } else {
    return TAO_CAN_EINVAL;
  }
  if (rc != TAO_CAN_OK) {
    const int e = bus->last_errno;
    tao_can_close(bus);
    bus->last_errno = e;
    return rc;
  }
  snprintf(bus->name, sizeof(bus->name), "%s", name);
  bus->recv_own = opts ? (opts->recv_own != 0) : 0;
  if (bus->kind == TAO_CAN_KIND_UDP && !bus->recv_own) (void)tao_can_udp_drop_own_in_kernel(bus);
  /* Receive times from the kernel (when the frame arrived, not when it was read): best effort. */
  const int on = 1;
  (void)setsockopt(bus->fd, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof(on));
  if (bus->kind == TAO_CAN_KIND_SOCKETCAN && bus->recv_own) {
    if (setsockopt(bus->fd, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &on, sizeof(on)) != 0) {
      bus->last_errno = errno;
      tao_can_close(bus);
      return TAO_CAN_EIO;
    }
  }
  return TAO_CAN_OK;
}

void tao_can_close(tao_can_bus_t *bus) {
  if (!bus) return;
  if (bus->tx_fd >= 0 && bus->tx_fd != bus->fd) close(bus->tx_fd);
  if (bus->fd >= 0) close(bus->fd);
  reset(bus);
}

int tao_can_fd(const tao_can_bus_t *bus) { return bus ? bus->fd : -1; }

int tao_can_set_filters(tao_can_bus_t *bus, const tao_can_filter_t *filters, unsigned n) {
  if (!bus || bus->fd < 0 || n > TAO_CAN_MAX_FILTERS || (n > 0 && !filters)) return TAO_CAN_EINVAL;
  bus->nfilters = n;
  for (unsigned i = 0; i < n; ++i) bus->filters[i] = filters[i];
  if (bus->kind == TAO_CAN_KIND_SOCKETCAN) return tao_can_socketcan_set_filters(bus);
  return TAO_CAN_OK;
}

int tao_can_filters_pass(const tao_can_bus_t *bus, const struct canfd_frame *f) {
  if (bus->nfilters == 0) return 1;
  for (unsigned i = 0; i < bus->nfilters; ++i) {
    if ((f->can_id & bus->filters[i].mask) == (bus->filters[i].id & bus->filters[i].mask)) return 1;
  }
  return 0;
}

/* A frame the kernel did not take: counted by why. */
static int tx_refused(tao_can_bus_t *bus, ssize_t n) {
  if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS)) {
    bus->stats.tx_full++;
    return TAO_CAN_TXFULL;
  }
  bus->last_errno = (n < 0) ? errno : EIO;
  bus->stats.tx_errors++;
  return TAO_CAN_EIO;
}

int tao_can_send(tao_can_bus_t *bus, const struct canfd_frame *frame) {
  if (!bus || bus->fd < 0 || !frame || !tao_can_len_valid(frame->len)) return TAO_CAN_EINVAL;
  ssize_t n;
  if (bus->kind == TAO_CAN_KIND_SOCKETCAN) {
    n = write(bus->fd, frame, CANFD_MTU);
  } else {
    n = send(bus->tx_fd, frame, CANFD_MTU, MSG_DONTWAIT);
  }
  if (n == (ssize_t)CANFD_MTU) {
    bus->stats.tx_frames++;
    return TAO_CAN_OK;
  }
  return tx_refused(bus, n);
}

int tao_can_send_many(tao_can_bus_t *bus, const struct canfd_frame *frames, unsigned n) {
  if (!bus || bus->fd < 0 || (n > 0 && !frames)) return TAO_CAN_EINVAL;
  for (unsigned i = 0; i < n; ++i) {
    if (!tao_can_len_valid(frames[i].len)) return TAO_CAN_EINVAL;
  }
  int rc = TAO_CAN_OK;
  unsigned i = 0;
  while (i < n) {
    enum { kBatch = 16 };
    struct mmsghdr mm[kBatch];
    struct iovec iov[kBatch];
    const unsigned m = (n - i) < kBatch ? (n - i) : kBatch;
    memset(mm, 0, sizeof mm);
    for (unsigned j = 0; j < m; ++j) {
      iov[j].iov_base = (void *)&frames[i + j];
      iov[j].iov_len = CANFD_MTU;
      mm[j].msg_hdr.msg_iov = &iov[j];
      mm[j].msg_hdr.msg_iovlen = 1;
    }
    const int sent = sendmmsg(bus->tx_fd, mm, m, MSG_DONTWAIT);
    if (sent > 0) {
      bus->stats.tx_frames += (uint64_t)sent;
      i += (unsigned)sent;
      continue;
    }
    /* frames[i] was refused: counted and dropped as one tao_can_send would; the rest still go */
    const int r = tx_refused(bus, sent < 0 ? -1 : 0);
    if (rc == TAO_CAN_OK) rc = r;
    ++i;
  }
  return rc;
}

/* One datagram/read that is not a well-formed frame is counted and skipped; never returned. */
static int well_formed(ssize_t n, struct canfd_frame *f) {
  if (n == (ssize_t)CANFD_MTU) {
    if (!tao_can_len_valid(f->len)) return 0;
    f->flags |= CANFD_FDF; /* older kernels do not set it on receive */
    return 1;
  }
  if (n == (ssize_t)CAN_MTU) {
    if (f->len > CAN_MAX_DLEN) return 0;
    f->flags = 0; /* classical frame: the bytes there are len8_dlc/padding, not FD flags */
    return 1;
  }
  return 0;
}

/* A receive syscall failed (errno): kept and counted. */
static int rx_failed(tao_can_bus_t *bus) {
  bus->last_errno = errno;
  bus->stats.rx_errors++;
  return TAO_CAN_EIO;
}

int tao_can_recv(tao_can_bus_t *bus, struct canfd_frame *frame, uint64_t *t_ns, int64_t timeout_us) {
  if (!bus || bus->fd < 0 || !frame) return TAO_CAN_EINVAL;
  const uint64_t start = timeout_us > 0 ? tao_can_now_ns() : 0;
  for (;;) {
    while (bus->rxq_head < bus->rxq_len) {
      tao_can_rx_entry_t *e = &bus->rxq[bus->rxq_head++];
      if (e->own) { /* without the kernel filter (SO_ATTACH_FILTER refused) our own frames arrive: dropped, counted */
        bus->stats.rx_own++;
        continue;
      }
      if (!well_formed(e->size, &e->frame)) {
        bus->stats.rx_malformed++;
        continue;
      }
      if (bus->kind == TAO_CAN_KIND_UDP && !tao_can_filters_pass(bus, &e->frame)) {
        bus->stats.rx_filtered++;
        continue;
      }
      *frame = e->frame;
      if (t_ns) *t_ns = e->stamp_ns ? e->stamp_ns : tao_can_now_ns();
      bus->stats.rx_frames++;
      return TAO_CAN_OK;
    }
    if (timeout_us != 0) {
      /* ppoll, not poll: a real-time caller waits to its deadline to the microsecond, not to the next ms. */
      struct timespec wait = {0, 0};
      const struct timespec *wait_p = &wait;
      if (timeout_us < 0) {
        wait_p = NULL;
      } else {
        const uint64_t spent_ns = tao_can_now_ns() - start;
        const uint64_t total_ns = (uint64_t)timeout_us * 1000u;
        if (spent_ns < total_ns) {
          wait.tv_sec = (time_t)((total_ns - spent_ns) / 1000000000u);
          wait.tv_nsec = (long)((total_ns - spent_ns) % 1000000000u);
        }
      }
      struct pollfd pfd = {.fd = bus->fd, .events = POLLIN, .revents = 0};
      const int pr = ppoll(&pfd, 1, wait_p, NULL);
      if (pr < 0) {
        if (errno == EINTR) continue;
        return rx_failed(bus);
      }
      if (pr == 0) return TAO_CAN_TIMEOUT;
    }
    const int got = fill_rxq(bus);
    if (got > 0) continue;
    if (got < 0) {
      if (errno == EINTR) continue;
      return rx_failed(bus);
    }
    if (timeout_us == 0) return TAO_CAN_TIMEOUT;
    /* readable, yet nothing to read (another reader of the socket, a spurious wake-up): wait again */
  }
}

const char *tao_can_describe(const tao_can_bus_t *bus, char *buf, size_t size) {
  if (!buf || size == 0) return buf;
  if (!bus || bus->kind == TAO_CAN_KIND_NONE) {
    snprintf(buf, size, "closed");
  } else if (bus->kind == TAO_CAN_KIND_SOCKETCAN) {
    snprintf(buf, size, "socketcan:%s", bus->name);
  } else {
    snprintf(buf, size, "udp:%s@%u.%u.%u.%u:%u", bus->name, (bus->udp_group >> 24) & 0xFFu,
             (bus->udp_group >> 16) & 0xFFu, (bus->udp_group >> 8) & 0xFFu, bus->udp_group & 0xFFu, bus->udp_port);
  }
  return buf;
}

const char *tao_can_strerror(int rc) {
  switch (rc) {
    case TAO_CAN_OK: return "ok";
    case TAO_CAN_TIMEOUT: return "timeout";
    case TAO_CAN_TXFULL: return "tx queue full (frame dropped)";
    case TAO_CAN_EINVAL: return "invalid argument";
    case TAO_CAN_ENODEV: return "no such CAN interface (or no PF_CAN in this kernel)";
    case TAO_CAN_EIO: return "socket error";
    default: return "unknown error";
  }
}
