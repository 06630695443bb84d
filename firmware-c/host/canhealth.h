/*
 * The SocketCAN interface's own bus health for the node (EcuStatus.CanBusState, EcuInfo TEC/REC),
 * from what Linux reports, when it reports it:
 * - error frames (CAN_RAW_ERR_FILTER): controller state changes (CAN_ERR_CRTL: warning, passive,
 *   back to active), bus-off, restarted, and the counters in data[6]/data[7] when CAN_ERR_CNT is
 *   set;
 * - rtnetlink (what `ip -details -statistics link show can0` reads): IFLA_CAN_STATE and
 *   IFLA_CAN_BERR_COUNTER of a real CAN interface.
 * A vcan interface has neither (it is no CAN controller): the health stays error-active with both
 * counters 0, and regen-ecu-c says so when it starts.
 */
#ifndef REGEN_CANHEALTH_H
#define REGEN_CANHEALTH_H

#include <linux/can.h>
#include <stddef.h>

#include "node.h"

typedef struct {
    regen_can_state_t state;
    unsigned tec, rec;
    int reported; /* the interface has reported state or counters at least once */
} canhealth_t;

/* An error frame (CAN_ERR_FLAG set) updates the health; returns 1 if it was one. */
int canhealth_error_frame(const struct can_frame *cf, canhealth_t *h);

/* Parses an RTM_NEWLINK reply: 1 if it held CAN state or counters (then in h), 0 if not. */
int canhealth_parse_link(const void *msg, size_t len, canhealth_t *h);

/* Asks rtnetlink for the interface's CAN state and counters: 1 reported, 0 not a CAN controller
 * (vcan), -1 netlink failed. */
int canhealth_query(int ifindex, canhealth_t *h);

void canhealth_to_node(const canhealth_t *h, regen_bus_health_t *out);

#endif
