/* tao/can_transport.h — one CAN FD bus, opened by name: SocketCAN raw sockets or a udp multicast bus.
 *
 * Both transports move the same bytes: a Linux `struct canfd_frame` (72 bytes). Bus semantics: every other
 * node on the bus receives every frame; a node does not receive its own frames back (like CAN_RAW with
 * CAN_RAW_RECV_OWN_MSGS off) unless opts.recv_own is set.
 *
 * Bus specs (tao_can_open):
 *   "socketcan:vcan0"   PF_CAN raw socket, CAN FD frames enabled, on interface vcan0 (or can0, ...).
 *   "udp:vcan0"         udp multicast on loopback only: group 239.255.67.G, port 42000+G, ttl 0,
 *                       IP_MULTICAST_LOOP on, IP_MULTICAST_IF 127.0.0.1. G = the name's trailing number + 1
 *                       (vcan0 -> 1, vcan1 -> 2), or 101 + (FNV-1a(name) mod 150) for a name without one.
 *   "udp:vcan0@239.255.67.9:42009"  the same with an explicit group and port (must be 239.255.x.y).
 *   "auto:vcan0" / "vcan0"  socketcan where the interface exists and PF_CAN works, else udp; tao_can_describe()
 *                       then says which was chosen.
 *
 * Threading: one bus handle per thread. No heap: the handle is caller storage. After tao_can_open, send and recv
 * make exactly one syscall each (recv: poll + read when timeout_us > 0), never allocate.
 * Timestamps: CLOCK_MONOTONIC [ns] taken right after the frame was read (same clock for both transports).
 */
#ifndef TAO_CAN_TRANSPORT_H
#define TAO_CAN_TRANSPORT_H

#include <linux/can.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Return codes: 0 ok, > 0 benign, < 0 errors. */
enum {
  TAO_CAN_OK = 0,
  TAO_CAN_TIMEOUT = 1,    /* recv: nothing arrived within timeout_us */
  TAO_CAN_TXFULL = 2,     /* send: tx queue full (EAGAIN/ENOBUFS): frame dropped and counted, bus still usable */
  TAO_CAN_EINVAL = -1,    /* bad argument: spec, name, frame length, filter count */
  TAO_CAN_ENODEV = -2,    /* socketcan: no such interface / PF_CAN missing in this kernel */
  TAO_CAN_EIO = -3,       /* any other socket error (errno kept in tao_can_bus_t.last_errno) */
};

typedef enum { TAO_CAN_KIND_NONE = 0, TAO_CAN_KIND_SOCKETCAN = 1, TAO_CAN_KIND_UDP = 2 } tao_can_kind_t;

#define TAO_CAN_NAME_MAX 32    /* bus name incl. NUL, e.g. "vcan0" */
#define TAO_CAN_MAX_FILTERS 16 /* accept list; no filter = accept every frame */

/* Accept a frame when (frame.can_id & mask) == (id & mask); like struct can_filter. */
typedef struct {
  uint32_t id;
  uint32_t mask;
} tao_can_filter_t;

typedef struct {
  int recv_own; /* 1: also receive the frames this handle sent (default 0, real-CAN-like) */
} tao_can_opts_t;

/* Counters of one handle; monotonically increasing from open. */
typedef struct {
  uint64_t tx_frames;     /* frames handed to the kernel */
  uint64_t tx_full;       /* frames dropped because the tx queue was full (EAGAIN/ENOBUFS) */
  uint64_t tx_errors;     /* other send errors */
  uint64_t rx_frames;     /* frames returned to the caller */
  uint64_t rx_filtered;   /* udp: frames dropped by the accept list (socketcan filters in the kernel) */
  uint64_t rx_own;        /* udp: own frames dropped after recvfrom (recv_own off, no kernel filter) */
  uint64_t rx_malformed;  /* datagrams/reads that are not a CAN/CAN FD frame (size, len > 64, bad flags) */
  uint64_t rx_errors;     /* other receive errors */
} tao_can_stats_t;

/* The handle (caller storage; fields are read-only for users). */
typedef struct {
  int fd;
  tao_can_kind_t kind;
  int recv_own;
  char name[TAO_CAN_NAME_MAX];
  uint32_t udp_group;   /* udp: group address, host byte order */
  uint16_t udp_port;    /* udp: port, host byte order */
  uint16_t own_port;    /* udp: source port of our own datagrams (to drop them on receive) */
  int udp_own_in_kernel; /* udp, recv_own off: 1 = a socket filter drops our own datagrams in the kernel
                          * (no wake-up, no recvfrom for them); 0 = dropped after recvfrom (rx_own) */
  int tx_fd;            /* udp: the send socket (ephemeral port); socketcan: == fd */
  unsigned nfilters;
  tao_can_filter_t filters[TAO_CAN_MAX_FILTERS];
  tao_can_stats_t stats;
  int last_errno;
} tao_can_bus_t;

/* Open a bus (see the spec grammar above). opts may be NULL. On error the handle is left closed (fd -1). */
int tao_can_open(tao_can_bus_t *bus, const char *spec, const tao_can_opts_t *opts);
void tao_can_close(tao_can_bus_t *bus);

/* Non-blocking send of one frame: frame->len must be a valid CAN FD length (0..8,12,16,20,24,32,48,64).
 * Returns TAO_CAN_OK, TAO_CAN_TXFULL (counted, dropped) or an error. */
int tao_can_send(tao_can_bus_t *bus, const struct canfd_frame *frame);

/* Receive one frame that passes the filters. timeout_us: 0 = poll once, < 0 = wait forever.
 * Classical CAN frames arrive as canfd_frame with flags 0 and len <= 8. *t_ns (may be NULL): when the frame
 * arrived, CLOCK_MONOTONIC [ns] (the kernel's SO_TIMESTAMPNS stamp; the read time where there is none).
 * Returns TAO_CAN_OK, TAO_CAN_TIMEOUT or an error. */
int tao_can_recv(tao_can_bus_t *bus, struct canfd_frame *frame, uint64_t *t_ns, int64_t timeout_us);

/* Replace the accept list (n <= TAO_CAN_MAX_FILTERS; n = 0 accepts everything). */
int tao_can_set_filters(tao_can_bus_t *bus, const tao_can_filter_t *filters, unsigned n);

/* "socketcan:vcan0" or "udp:vcan0@239.255.67.1:42001" into buf; returns buf. */
const char *tao_can_describe(const tao_can_bus_t *bus, char *buf, size_t size);

/* The file descriptor to poll for received frames (for event loops). */
int tao_can_fd(const tao_can_bus_t *bus);

/* 1 when len is one of the CAN FD payload sizes; tao_can_dlc_to_len/len_to_dlc map the 4-bit DLC. */
int tao_can_len_valid(unsigned len);
unsigned tao_can_dlc_to_len(unsigned dlc);
unsigned tao_can_len_to_dlc(unsigned len); /* rounds up to the next valid size; > 64 -> 15 */

const char *tao_can_strerror(int rc);

#ifdef __cplusplus
}
#endif
#endif
