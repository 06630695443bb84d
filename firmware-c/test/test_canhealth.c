/*
 * The SocketCAN shim's reading of bus health (host/canhealth.c): error frames as the kernel sends
 * them, and an rtnetlink RTM_NEWLINK reply of a CAN interface and of a vcan one, built here byte
 * for byte as the kernel lays them out (linux/rtnetlink.h, linux/can/netlink.h).
 */
#include <linux/can/error.h>
#include <linux/can/netlink.h>
#include <linux/if_link.h>
#include <linux/netlink.h>
#include <linux/rtnetlink.h>
#include <string.h>

#include "canhealth.h"
#include "check.h"

int failures;
long checks;

static unsigned char buf[512];

/* Appends an attribute at *off (aligned), returns where its payload starts. */
static size_t attr(size_t *off, unsigned short type, const void *data, size_t len)
{
    struct rtattr *a = (struct rtattr *)(buf + *off);
    size_t start = *off;
    a->rta_type = type;
    a->rta_len = (unsigned short)RTA_LENGTH(len);
    if (data != NULL) {
        memcpy(RTA_DATA(a), data, len);
    }
    *off += RTA_ALIGN(a->rta_len);
    return start;
}

static void close_nest(size_t start, size_t off)
{
    ((struct rtattr *)(buf + start))->rta_len = (unsigned short)(off - start);
}

/* An RTM_NEWLINK for a link of `kind`; with CAN data when can_data. Returns its length. */
static size_t link_reply(const char *kind, int can_data, __u32 state, __u16 tx, __u16 rx)
{
    struct nlmsghdr *nh = (struct nlmsghdr *)buf;
    size_t off = NLMSG_LENGTH(sizeof(struct ifinfomsg)), li, data;
    memset(buf, 0, sizeof buf);
    nh->nlmsg_type = RTM_NEWLINK;
    attr(&off, IFLA_IFNAME, "can0", 5);
    li = attr(&off, IFLA_LINKINFO, NULL, 0);
    attr(&off, IFLA_INFO_KIND, kind, strlen(kind) + 1);
    if (can_data) {
        struct can_berr_counter bc;
        bc.txerr = tx;
        bc.rxerr = rx;
        data = attr(&off, IFLA_INFO_DATA, NULL, 0);
        attr(&off, IFLA_CAN_STATE, &state, sizeof state);
        attr(&off, IFLA_CAN_BERR_COUNTER, &bc, sizeof bc);
        close_nest(data, off);
    }
    close_nest(li, off);
    nh->nlmsg_len = (__u32)off;
    return off;
}

static struct can_frame err(canid_t classes, unsigned ctrl, unsigned tec, unsigned rec)
{
    struct can_frame f;
    memset(&f, 0, sizeof f);
    f.can_id = CAN_ERR_FLAG | classes;
    f.can_dlc = CAN_ERR_DLC;
    f.data[1] = (__u8)ctrl;
    f.data[6] = (__u8)tec;
    f.data[7] = (__u8)rec;
    return f;
}

int main(void)
{
    canhealth_t h;
    regen_bus_health_t b;
    struct can_frame f;
    size_t n;
    memset(&h, 0, sizeof h);
    /* A data frame is no error frame. */
    memset(&f, 0, sizeof f);
    f.can_id = 0x80;
    CHECK(!canhealth_error_frame(&f, &h) && !h.reported);
    f = err(CAN_ERR_CRTL, CAN_ERR_CRTL_TX_PASSIVE, 0, 0);
    CHECK(canhealth_error_frame(&f, &h) && h.state == REGEN_CAN_ERROR_PASSIVE && h.reported);
    f = err(CAN_ERR_BUSOFF, 0, 0, 0);
    CHECK(canhealth_error_frame(&f, &h) && h.state == REGEN_CAN_BUS_OFF);
    f = err(CAN_ERR_RESTARTED, 0, 0, 0);
    CHECK(canhealth_error_frame(&f, &h) && h.state == REGEN_CAN_ERROR_ACTIVE);
    f = err(CAN_ERR_CRTL | CAN_ERR_CNT, CAN_ERR_CRTL_ACTIVE, 97, 3);
    CHECK(canhealth_error_frame(&f, &h) && h.tec == 97 && h.rec == 3 && h.state == REGEN_CAN_ERROR_ACTIVE);
    /* The node gets the worse of the reported state and the counters'. */
    canhealth_to_node(&h, &b);
    CHECK(b.state == REGEN_CAN_ERROR_WARNING && b.tec == 97 && b.rec == 3);
    /* rtnetlink: a CAN interface reports its state and counters; vcan reports neither. */
    memset(&h, 0, sizeof h);
    n = link_reply("can", 1, CAN_STATE_ERROR_PASSIVE, 130, 5);
    CHECK(canhealth_parse_link(buf, n, &h) == 1 && h.state == REGEN_CAN_ERROR_PASSIVE && h.tec == 130 && h.rec == 5);
    memset(&h, 0, sizeof h);
    n = link_reply("vcan", 0, 0, 0, 0);
    CHECK(canhealth_parse_link(buf, n, &h) == 0 && !h.reported && h.tec == 0);
    n = link_reply("can", 1, CAN_STATE_BUS_OFF, 256, 0);
    CHECK(canhealth_parse_link(buf, n, &h) == 1 && h.state == REGEN_CAN_BUS_OFF);
    canhealth_to_node(&h, &b);
    CHECK(b.state == REGEN_CAN_BUS_OFF && b.tec == 255);
    if (failures) {
        TPRINTF("test_canhealth: %d of %ld checks failed\n", failures, checks);
        return 1;
    }
    TPRINTF("test_canhealth: all %ld checks passed\n", checks);
    return 0;
}
