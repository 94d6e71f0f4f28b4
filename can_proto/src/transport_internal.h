/* Shared between the transport front end (transport.c) and its two back ends. Not installed. */
#ifndef TAO_CAN_TRANSPORT_INTERNAL_H
#define TAO_CAN_TRANSPORT_INTERNAL_H
#include <sys/types.h>

#include "tao/can_transport.h"

int tao_can_udp_open(tao_can_bus_t *bus, const char *name, const char *group_port);
int tao_can_socketcan_open(tao_can_bus_t *bus, const char *name);
int tao_can_socketcan_available(const char *name);
int tao_can_socketcan_set_filters(tao_can_bus_t *bus);
int tao_can_filters_pass(const tao_can_bus_t *bus, const struct canfd_frame *f);
uint64_t tao_can_now_ns(void);
/* Read one datagram into f (*n = its size or -1); returns 0 when it was our own frame (dropped, counted). */
int tao_can_udp_read(tao_can_bus_t *bus, struct canfd_frame *f, ssize_t *n);
/* Attach the kernel filter that drops our own datagrams; 1 if attached (else they are dropped after recvfrom). */
int tao_can_udp_drop_own_in_kernel(tao_can_bus_t *bus);
#endif
