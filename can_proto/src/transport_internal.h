/* Shared between the transport front end (transport.c) and its two back ends. Not installed. */
#ifndef TAO_CAN_TRANSPORT_INTERNAL_H
#define TAO_CAN_TRANSPORT_INTERNAL_H
#include <sys/socket.h>
#include <sys/types.h>

#include "tao/can_transport.h"

int tao_can_udp_open(tao_can_bus_t *bus, const char *name, const char *group_port);
int tao_can_socketcan_open(tao_can_bus_t *bus, const char *name);
int tao_can_socketcan_available(const char *name);
int tao_can_socketcan_set_filters(tao_can_bus_t *bus);
int tao_can_filters_pass(const tao_can_bus_t *bus, const struct canfd_frame *f);
uint64_t tao_can_now_ns(void);
/* recvmsg of one frame/datagram into buf; *stamp_ns = the kernel's receive time (SO_TIMESTAMPNS) on
 * CLOCK_MONOTONIC, 0 if it gave none. from/fromlen as for recvfrom (NULL for none). */
ssize_t tao_can_recv_stamped(int fd, void *buf, size_t len, int flags, void *from, socklen_t *fromlen,
                             uint64_t *stamp_ns);
/* Read one datagram into f (*n = its size or -1); returns 0 when it was our own frame (dropped, counted). */
int tao_can_udp_read(tao_can_bus_t *bus, struct canfd_frame *f, ssize_t *n, uint64_t *stamp_ns);
/* Attach the kernel filter that drops our own datagrams; 1 if attached (else they are dropped after recvfrom). */
int tao_can_udp_drop_own_in_kernel(tao_can_bus_t *bus);
#endif
