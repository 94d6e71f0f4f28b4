/* Transport front end: bus spec parsing, the auto choice, filters, send/recv common to both back ends. */
#define _GNU_SOURCE
#include <errno.h>
#include <linux/can/raw.h>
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

ssize_t tao_can_recv_stamped(int fd, void *buf, size_t len, int flags, void *from, socklen_t *fromlen,
                             uint64_t *stamp_ns) {
  struct iovec iov = {.iov_base = buf, .iov_len = len};
  union {
    char buf[CMSG_SPACE(sizeof(struct timespec))];
    struct cmsghdr align;
  } ctl;
  struct msghdr msg = {.msg_name = from, .msg_namelen = fromlen ? *fromlen : 0, .msg_iov = &iov, .msg_iovlen = 1,
                       .msg_control = ctl.buf, .msg_controllen = sizeof(ctl.buf)};
  const ssize_t n = recvmsg(fd, &msg, flags);
  if (fromlen) *fromlen = msg.msg_namelen;
  *stamp_ns = 0;
  if (n < 0) return n;
  for (struct cmsghdr *c = CMSG_FIRSTHDR(&msg); c; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_level != SOL_SOCKET || c->cmsg_type != SCM_TIMESTAMPNS) continue;
    struct timespec rt, now_rt, now_mono;
    memcpy(&rt, CMSG_DATA(c), sizeof rt);
    /* The kernel stamps on CLOCK_REALTIME; moved to CLOCK_MONOTONIC by the clocks' offset now. */
    clock_gettime(CLOCK_REALTIME, &now_rt);
    clock_gettime(CLOCK_MONOTONIC, &now_mono);
    const int64_t age = ((int64_t)now_rt.tv_sec - (int64_t)rt.tv_sec) * 1000000000LL + (now_rt.tv_nsec - rt.tv_nsec);
    const int64_t mono = (int64_t)now_mono.tv_sec * 1000000000LL + now_mono.tv_nsec;
    if (age >= 0 && age < mono) *stamp_ns = (uint64_t)(mono - age);
  }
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
  if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS)) {
    bus->stats.tx_full++;
    return TAO_CAN_TXFULL;
  }
  bus->last_errno = (n < 0) ? errno : EIO;
  bus->stats.tx_errors++;
  return TAO_CAN_EIO;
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

int tao_can_recv(tao_can_bus_t *bus, struct canfd_frame *frame, uint64_t *t_ns, int64_t timeout_us) {
  if (!bus || bus->fd < 0 || !frame) return TAO_CAN_EINVAL;
  const uint64_t start = tao_can_now_ns();
  for (;;) {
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
      bus->last_errno = errno;
      bus->stats.rx_errors++;
      return TAO_CAN_EIO;
    }
    if (pr == 0) return TAO_CAN_TIMEOUT;
    struct canfd_frame f;
    memset(&f, 0, sizeof(f));
    ssize_t n;
    int accept = 1;
    uint64_t stamp = 0;
    if (bus->kind == TAO_CAN_KIND_SOCKETCAN) {
      n = tao_can_recv_stamped(bus->fd, &f, sizeof(f), 0, NULL, NULL, &stamp);
    } else {
      accept = tao_can_udp_read(bus, &f, &n, &stamp);
    }
    if (n < 0) {
      if (errno == EAGAIN || errno == EINTR) continue;
      bus->last_errno = errno;
      bus->stats.rx_errors++;
      return TAO_CAN_EIO;
    }
    if (!accept) continue; /* own frame, counted by the udp back end */
    if (!well_formed(n, &f)) {
      bus->stats.rx_malformed++;
      continue;
    }
    if (bus->kind == TAO_CAN_KIND_UDP && !tao_can_filters_pass(bus, &f)) {
      bus->stats.rx_filtered++;
      continue;
    }
    *frame = f;
    if (t_ns) *t_ns = stamp ? stamp : tao_can_now_ns();
    bus->stats.rx_frames++;
    return TAO_CAN_OK;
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
