/*
 * A recording fake of the C2000Ware driverlib CAN calls the board layer (c2000/) makes, so that
 * layer is compiled and tested on the host. On a board the same #include "driverlib.h" finds
 * C2000Ware's own header (driverlib/<device>/driverlib/driverlib.h) instead.
 *
 * The declarations are those of C2000Ware's driverlib/f2837xd/driverlib/can.h and
 * driverlib/f28003x/driverlib/can.h (c2000ware-core-sdk, the DCAN module of the TMS320F28379D and
 * TMS320F280039C; identical in f28002x, f28004x, f280013x, f280015x), and the flag values those
 * headers and inc/hw_can.h define. `make check-driverlib C2000WARE=<c2000ware-core-sdk>`
 * compiles these declarations against the real ones (tools/check_driverlib.py).
 *
 * What the fake models of the DCAN (TMS320F2837xD TRM, "Controller Area Network"): 32 message
 * objects; a received frame sets an object's NewDat and IntPnd; CAN_getInterruptCause returns the
 * status interrupt (0x8000) first, then the lowest pending object; reading the status register
 * (CAN_getStatus) clears the status interrupt; CAN_readMessage copies exactly DLC bytes, one per
 * 16-bit element, and clears NewDat; CAN_sendMessage sets TxRqst and overwrites a frame still
 * waiting in that object; pending objects leave lowest number first.
 */
#ifndef REGEN_FAKE_DRIVERLIB_H
#define REGEN_FAKE_DRIVERLIB_H

#include <stdbool.h>
#include <stdint.h>

#define CANA_BASE 0x00048000U
#define CANB_BASE 0x0004A000U

typedef enum { CAN_MSG_FRAME_STD, CAN_MSG_FRAME_EXT } CAN_MsgFrameType;
typedef enum {
    CAN_MSG_OBJ_TYPE_TX,
    CAN_MSG_OBJ_TYPE_TX_REMOTE,
    CAN_MSG_OBJ_TYPE_RX,
    CAN_MSG_OBJ_TYPE_RXTX_REMOTE
} CAN_MsgObjType;

#define CAN_MSG_OBJ_TX_INT_ENABLE 0x800U
#define CAN_MSG_OBJ_RX_INT_ENABLE 0x400U
#define CAN_MSG_OBJ_USE_ID_FILTER 0x00000001U
#define CAN_MSG_OBJ_USE_EXT_FILTER 0x80000000U
#define CAN_MSG_OBJ_NO_FLAGS 0x00000000U

#define CAN_INT_ERROR 0x00000008UL
#define CAN_INT_STATUS 0x00000004UL
#define CAN_INT_IE0 0x00000002UL

#define CAN_STATUS_BUS_OFF 0x00000080U
#define CAN_STATUS_EWARN 0x00000040U
#define CAN_STATUS_EPASS 0x00000020U
#define CAN_STATUS_RXOK 0x00000010U
#define CAN_STATUS_TXOK 0x00000008U

#define CAN_GLOBAL_INT_CANINT0 0x00000001U
#define CAN_INT_INT0ID_STATUS 0x8000U

void CAN_initModule(uint32_t base);
void CAN_setBitTiming(uint32_t base, uint16_t prescaler, uint16_t prescalerExtension, uint16_t tSeg1, uint16_t tSeg2,
                      uint16_t sjw);
void CAN_setupMessageObject(uint32_t base, uint32_t objID, uint32_t msgID, CAN_MsgFrameType frame,
                            CAN_MsgObjType msgType, uint32_t msgIDMask, uint32_t flags, uint16_t msgLen);
void CAN_enableInterrupt(uint32_t base, uint32_t intFlags);
void CAN_enableGlobalInterrupt(uint32_t base, uint16_t intFlags);
void CAN_enableAutoBusOn(uint32_t base);
void CAN_setAutoBusOnTime(uint32_t base, uint32_t onTime);
void CAN_startModule(uint32_t base);
uint32_t CAN_getInterruptCause(uint32_t base);
uint16_t CAN_getStatus(uint32_t base);
bool CAN_getErrorCount(uint32_t base, uint32_t *rxCount, uint32_t *txCount);
uint32_t CAN_getTxRequests(uint32_t base);
void CAN_clearInterruptStatus(uint32_t base, uint32_t intClr);
void CAN_clearGlobalInterruptStatus(uint32_t base, uint16_t intFlags);
void CAN_sendMessage(uint32_t base, uint32_t objID, uint16_t msgLen, const uint16_t *msgData);
bool CAN_readMessage(uint32_t base, uint32_t objID, uint16_t *msgData);

/* ---- the fake's side: what the tests script and inspect ---- */

typedef enum {
    FAKE_INIT_MODULE = 1,
    FAKE_SET_BIT_TIMING,
    FAKE_SETUP_OBJECT,
    FAKE_ENABLE_INTERRUPT,
    FAKE_ENABLE_GLOBAL_INTERRUPT,
    FAKE_ENABLE_AUTO_BUS_ON,
    FAKE_SET_AUTO_BUS_ON_TIME,
    FAKE_START_MODULE,
    FAKE_GET_INTERRUPT_CAUSE,
    FAKE_GET_STATUS,
    FAKE_GET_ERROR_COUNT,
    FAKE_GET_TX_REQUESTS,
    FAKE_CLEAR_INTERRUPT_STATUS,
    FAKE_CLEAR_GLOBAL_INTERRUPT_STATUS,
    FAKE_SEND_MESSAGE,
    FAKE_READ_MESSAGE
} fake_call_t;

/* One recorded call: which, on which base, and its integer arguments in order. */
typedef struct {
    fake_call_t call;
    uint32_t base;
    uint32_t arg[6];
} fake_record_t;

#define FAKE_LOG_MAX 48u
#define FAKE_OBJECTS 32u

typedef struct {
    uint32_t id, mask, flags;
    CAN_MsgFrameType frame;
    CAN_MsgObjType type;
    uint16_t len;
    uint8_t configured, new_data, int_pending, tx_request;
    uint16_t data[8]; /* the last frame received or sent */
    uint16_t rx_dlc;
} fake_object_t;

typedef struct {
    fake_record_t log[FAKE_LOG_MAX];
    uint32_t log_len, log_dropped;
    fake_object_t obj[FAKE_OBJECTS + 1]; /* 1..32 */
    uint16_t status;          /* the ES register */
    uint8_t status_pending;   /* a status interrupt waits */
    uint32_t tec, rec;
    bool receive_passive;
    uint16_t global_int_flags;
    uint8_t started;
} fake_can_t;

extern fake_can_t fake_can;

void fake_can_reset(void);
/* A frame arrives for object obj (as the acceptance filter would put it there); dlc up to 15
 * as the DLC field allows. Returns 0 if obj is not a receive object. */
int fake_can_deliver(uint32_t obj, uint16_t dlc, const uint16_t *data);
/* A status change: ES becomes `status` and a status interrupt is pending. */
void fake_can_status(uint16_t status);
/* The bus takes the pending frames, lowest object first; up to max of them are copied to
 * objs/lens/datas. Returns how many left. */
uint32_t fake_can_transmit(uint32_t *objs, uint16_t *lens, uint16_t (*datas)[8], uint32_t max);
/* How many calls of this kind the log holds. */
uint32_t fake_can_calls(fake_call_t call);
void fake_can_clear_log(void);

#endif
