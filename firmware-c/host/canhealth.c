#include "canhealth.h"

#include <linux/can/error.h>
#include <linux/can/netlink.h>
#include <linux/if_link.h>
#include <linux/netlink.h>
#include <linux/rtnetlink.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

int canhealth_error_frame(const struct can_frame *cf, canhealth_t *h)
{
    canid_t e = cf->can_id;
    if (!(e & CAN_ERR_FLAG)) {
        return 0;
    }
    if (e & CAN_ERR_BUSOFF) {
        h->state = REGEN_CAN_BUS_OFF;
        h->reported = 1;
    } else if (e & CAN_ERR_RESTARTED) {
        h->state = REGEN_CAN_ERROR_ACTIVE;
        h->reported = 1;
    } else if ((e & CAN_ERR_CRTL) && cf->can_dlc >= 2) {
        unsigned c = cf->data[1];
        if (c & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) {
            h->state = REGEN_CAN_ERROR_PASSIVE;
        } else if (c & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) {
            h->state = REGEN_CAN_ERROR_WARNING;
        } else if (c & CAN_ERR_CRTL_ACTIVE) {
            h->state = REGEN_CAN_ERROR_ACTIVE;
        }
        h->reported = 1;
    }
    if ((e & CAN_ERR_CNT) && cf->can_dlc >= 8) {
        h->tec = cf->data[6];
        h->rec = cf->data[7];
        h->reported = 1;
    }
    return 1;
}

static regen_can_state_t of_linux(__u32 s)
{
    switch (s) {
    case CAN_STATE_ERROR_WARNING: return REGEN_CAN_ERROR_WARNING;
    case CAN_STATE_ERROR_PASSIVE: return REGEN_CAN_ERROR_PASSIVE;
    case CAN_STATE_BUS_OFF:
    case CAN_STATE_STOPPED: return REGEN_CAN_BUS_OFF;
    default: return REGEN_CAN_ERROR_ACTIVE;
    }
}

/* Walks the attributes [start, start + len) and calls back on each. */
#define FOR_ATTRS(a, start, len)                                                               \
    for (a = (const struct rtattr *)(start); RTA_OK(a, (int)(len)); a = RTA_NEXT(a, len))

int canhealth_parse_link(const void *msg, size_t len, canhealth_t *h)
{
    const struct nlmsghdr *nh = msg;
    int found = 0;
    for (; NLMSG_OK(nh, (unsigned)len); nh = NLMSG_NEXT(nh, len)) {
        const struct ifinfomsg *ifi;
        const struct rtattr *a;
        unsigned alen;
        if (nh->nlmsg_type != RTM_NEWLINK) {
            continue;
        }
        ifi = NLMSG_DATA(nh);
        alen = (unsigned)IFLA_PAYLOAD(nh);
        FOR_ATTRS(a, IFLA_RTA(ifi), alen)
        {
            const struct rtattr *li;
            unsigned lilen;
            if (a->rta_type != IFLA_LINKINFO) {
                continue;
            }
            lilen = RTA_PAYLOAD(a);
            FOR_ATTRS(li, RTA_DATA(a), lilen)
            {
                const struct rtattr *c;
                unsigned clen;
                if (li->rta_type != IFLA_INFO_DATA) {
                    continue;
                }
                clen = RTA_PAYLOAD(li);
                FOR_ATTRS(c, RTA_DATA(li), clen)
                {
                    if (c->rta_type == IFLA_CAN_STATE && RTA_PAYLOAD(c) >= sizeof(__u32)) {
                        __u32 st;
                        memcpy(&st, RTA_DATA(c), sizeof st);
                        h->state = of_linux(st);
                        found = 1;
                    } else if (c->rta_type == IFLA_CAN_BERR_COUNTER &&
                               RTA_PAYLOAD(c) >= sizeof(struct can_berr_counter)) {
                        struct can_berr_counter bc;
                        memcpy(&bc, RTA_DATA(c), sizeof bc);
                        h->tec = bc.txerr;
                        h->rec = bc.rxerr;
                        found = 1;
                    }
                }
            }
        }
    }
    if (found) {
        h->reported = 1;
    }
    return found;
}

int canhealth_query(int ifindex, canhealth_t *h)
{
    struct {
        struct nlmsghdr nh;
        struct ifinfomsg ifi;
    } req;
    char buf[8192];
    struct timeval tv = {0, 200000};
    ssize_t n;
    int rc;
    int fd = socket(AF_NETLINK, SOCK_RAW | SOCK_CLOEXEC, NETLINK_ROUTE);
    if (fd < 0) {
        return -1;
    }
    (void)setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    memset(&req, 0, sizeof req);
    req.nh.nlmsg_len = NLMSG_LENGTH(sizeof req.ifi);
    req.nh.nlmsg_type = RTM_GETLINK;
    req.nh.nlmsg_flags = NLM_F_REQUEST;
    req.ifi.ifi_family = AF_UNSPEC;
    req.ifi.ifi_index = ifindex;
    if (send(fd, &req, req.nh.nlmsg_len, 0) < 0 || (n = recv(fd, buf, sizeof buf, 0)) <= 0) {
        close(fd);
        return -1;
    }
    close(fd);
    rc = canhealth_parse_link(buf, (size_t)n, h);
    return rc;
}

void canhealth_to_node(const canhealth_t *h, regen_bus_health_t *out)
{
    regen_can_state_t by_counters = regen_can_state_of(h->tec, h->rec, 0);
    /* The worse of the reported state and what the counters say (a driver may report only one). */
    out->state = h->state > by_counters ? h->state : by_counters;
    out->tec = (uint8_t)(h->tec > 255u ? 255u : h->tec);
    out->rec = (uint8_t)(h->rec > 255u ? 255u : h->rec);
}
