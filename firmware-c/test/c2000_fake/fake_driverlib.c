/* The recording fake of C2000Ware's DCAN driverlib calls (see driverlib.h here). */
#include "driverlib.h"

#include <string.h>

fake_can_t fake_can;

static void record(fake_call_t call, uint32_t base, uint32_t a0, uint32_t a1, uint32_t a2, uint32_t a3, uint32_t a4,
                   uint32_t a5)
{
    fake_record_t *r;
    if (fake_can.log_len >= FAKE_LOG_MAX) {
        fake_can.log_dropped++;
        return;
    }
    r = &fake_can.log[fake_can.log_len++];
    r->call = call;
    r->base = base;
    r->arg[0] = a0;
    r->arg[1] = a1;
    r->arg[2] = a2;
    r->arg[3] = a3;
    r->arg[4] = a4;
    r->arg[5] = a5;
}

void fake_can_reset(void)
{
    memset(&fake_can, 0, sizeof fake_can);
}

void fake_can_clear_log(void)
{
    fake_can.log_len = 0;
    fake_can.log_dropped = 0;
}

uint32_t fake_can_calls(fake_call_t call)
{
    uint32_t i, n = 0;
    for (i = 0; i < fake_can.log_len; i++) {
        n += fake_can.log[i].call == call;
    }
    return n;
}

static fake_object_t *object(uint32_t obj)
{
    return obj >= 1u && obj <= FAKE_OBJECTS ? &fake_can.obj[obj] : NULL;
}

int fake_can_deliver(uint32_t obj, uint16_t dlc, const uint16_t *data)
{
    fake_object_t *o = object(obj);
    uint16_t i;
    if (o == NULL || !o->configured || o->type != CAN_MSG_OBJ_TYPE_RX || dlc > 15u) {
        return 0;
    }
    for (i = 0; i < 8u; i++) {
        o->data[i] = i < dlc ? (uint16_t)(data[i] & 0xFFu) : 0u;
    }
    o->rx_dlc = dlc;
    o->new_data = 1;
    o->int_pending = (o->flags & CAN_MSG_OBJ_RX_INT_ENABLE) != 0u;
    return 1;
}

void fake_can_status(uint16_t status)
{
    fake_can.status = status;
    fake_can.status_pending = 1;
}

uint32_t fake_can_transmit(uint32_t *objs, uint16_t *lens, uint16_t (*datas)[8], uint32_t max)
{
    uint32_t obj, n = 0;
    for (obj = 1; obj <= FAKE_OBJECTS; obj++) {
        fake_object_t *o = &fake_can.obj[obj];
        if (!o->tx_request) {
            continue;
        }
        o->tx_request = 0;
        if (n < max) {
            objs[n] = obj;
            lens[n] = o->len;
            memcpy(datas[n], o->data, sizeof o->data);
        }
        n++;
    }
    return n;
}

void CAN_initModule(uint32_t base)
{
    record(FAKE_INIT_MODULE, base, 0, 0, 0, 0, 0, 0);
    memset(fake_can.obj, 0, sizeof fake_can.obj); /* it clears the message RAM */
    fake_can.started = 0;
}

void CAN_setBitTiming(uint32_t base, uint16_t prescaler, uint16_t prescalerExtension, uint16_t tSeg1, uint16_t tSeg2,
                      uint16_t sjw)
{
    record(FAKE_SET_BIT_TIMING, base, prescaler, prescalerExtension, tSeg1, tSeg2, sjw, 0);
}

void CAN_setupMessageObject(uint32_t base, uint32_t objID, uint32_t msgID, CAN_MsgFrameType frame,
                            CAN_MsgObjType msgType, uint32_t msgIDMask, uint32_t flags, uint16_t msgLen)
{
    fake_object_t *o = object(objID);
    record(FAKE_SETUP_OBJECT, base, objID, msgID, (uint32_t)msgType, msgIDMask, flags, msgLen);
    if (o == NULL) {
        return;
    }
    memset(o, 0, sizeof *o);
    o->configured = 1;
    o->id = msgID;
    o->mask = msgIDMask;
    o->flags = flags;
    o->frame = frame;
    o->type = msgType;
    o->len = msgLen;
}

void CAN_enableInterrupt(uint32_t base, uint32_t intFlags)
{
    record(FAKE_ENABLE_INTERRUPT, base, intFlags, 0, 0, 0, 0, 0);
}

void CAN_enableGlobalInterrupt(uint32_t base, uint16_t intFlags)
{
    record(FAKE_ENABLE_GLOBAL_INTERRUPT, base, intFlags, 0, 0, 0, 0, 0);
    fake_can.global_int_flags = (uint16_t)(fake_can.global_int_flags | intFlags);
}

void CAN_enableAutoBusOn(uint32_t base)
{
    record(FAKE_ENABLE_AUTO_BUS_ON, base, 0, 0, 0, 0, 0, 0);
}

void CAN_setAutoBusOnTime(uint32_t base, uint32_t onTime)
{
    record(FAKE_SET_AUTO_BUS_ON_TIME, base, onTime, 0, 0, 0, 0, 0);
}

void CAN_startModule(uint32_t base)
{
    record(FAKE_START_MODULE, base, 0, 0, 0, 0, 0, 0);
    fake_can.started = 1;
}

uint32_t CAN_getInterruptCause(uint32_t base)
{
    uint32_t obj, cause = 0;
    if (fake_can.status_pending) {
        cause = CAN_INT_INT0ID_STATUS;
    } else {
        for (obj = 1; obj <= FAKE_OBJECTS; obj++) {
            if (fake_can.obj[obj].int_pending) {
                cause = obj;
                break;
            }
        }
    }
    record(FAKE_GET_INTERRUPT_CAUSE, base, cause, 0, 0, 0, 0, 0);
    return cause;
}

uint16_t CAN_getStatus(uint32_t base)
{
    uint16_t es = fake_can.status;
    record(FAKE_GET_STATUS, base, es, 0, 0, 0, 0, 0);
    fake_can.status_pending = 0; /* reading ES clears the status interrupt, TxOk, RxOk */
    fake_can.status = (uint16_t)(fake_can.status & ~(CAN_STATUS_TXOK | CAN_STATUS_RXOK | 0x7u));
    return es;
}

bool CAN_getErrorCount(uint32_t base, uint32_t *rxCount, uint32_t *txCount)
{
    record(FAKE_GET_ERROR_COUNT, base, fake_can.rec, fake_can.tec, 0, 0, 0, 0);
    *rxCount = fake_can.rec;
    *txCount = fake_can.tec;
    return fake_can.receive_passive;
}

uint32_t CAN_getTxRequests(uint32_t base)
{
    uint32_t obj, bits = 0;
    for (obj = 1; obj <= FAKE_OBJECTS; obj++) {
        if (fake_can.obj[obj].tx_request) {
            bits |= 1ul << (obj - 1u);
        }
    }
    record(FAKE_GET_TX_REQUESTS, base, bits, 0, 0, 0, 0, 0);
    return bits;
}

void CAN_clearInterruptStatus(uint32_t base, uint32_t intClr)
{
    fake_object_t *o = object(intClr);
    record(FAKE_CLEAR_INTERRUPT_STATUS, base, intClr, 0, 0, 0, 0, 0);
    if (intClr == CAN_INT_INT0ID_STATUS) {
        fake_can.status_pending = 0;
    } else if (o != NULL) {
        o->int_pending = 0;
    }
}

void CAN_clearGlobalInterruptStatus(uint32_t base, uint16_t intFlags)
{
    record(FAKE_CLEAR_GLOBAL_INTERRUPT_STATUS, base, intFlags, 0, 0, 0, 0, 0);
}

void CAN_sendMessage(uint32_t base, uint32_t objID, uint16_t msgLen, const uint16_t *msgData)
{
    fake_object_t *o = object(objID);
    uint16_t i;
    record(FAKE_SEND_MESSAGE, base, objID, msgLen, msgLen > 0 ? msgData[0] : 0u, 0, 0, 0);
    if (o == NULL || !o->configured || o->type != CAN_MSG_OBJ_TYPE_TX || msgLen != o->len) {
        return; /* driverlib ASSERTs that msgLen is the object's DLC */
    }
    for (i = 0; i < 8u; i++) {
        o->data[i] = i < msgLen ? msgData[i] : 0u;
    }
    o->tx_request = 1;
}

bool CAN_readMessage(uint32_t base, uint32_t objID, uint16_t *msgData)
{
    fake_object_t *o = object(objID);
    uint16_t i;
    record(FAKE_READ_MESSAGE, base, objID, o != NULL ? o->rx_dlc : 0u, 0, 0, 0, 0);
    if (o == NULL || !o->new_data) {
        return false;
    }
    /* Exactly DLC bytes, one per element (CAN_readDataReg(msgData, ..., DLC)); a DLC above 8
     * reads on past the 8 data bytes, as the real one does. */
    for (i = 0; i < o->rx_dlc; i++) {
        msgData[i] = i < 8u ? o->data[i] : 0u;
    }
    o->new_data = 0;
    return true;
}
