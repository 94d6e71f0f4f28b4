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
/* udp: 1 when a datagram from `from` (namelen bytes of it) came from this node's own send socket. */
int tao_can_udp_is_own(const tao_can_bus_t *bus, const void *from, socklen_t namelen);
/* Attach the kernel filter that drops our own datagrams; 1 if attached (else they are dropped after recvfrom). */
int tao_can_udp_drop_own_in_kernel(tao_can_bus_t *bus);
#endif
