#include "ir.h"
#include "config.h"

/* GP2Y0A02YK0F, 20-150 cm */
static const ir_point_t LONG_PTS[] = {
    {200, 2500}, {250, 2200}, {300, 2000}, {350, 1750}, {400, 1550}, {500, 1250},
    {600, 1050}, {700, 900}, {800, 800}, {900, 720}, {1000, 650}, {1100, 590},
    {1200, 540}, {1300, 500}, {1400, 460}, {1500, 420},
};
/* GP2D120, 4-30 cm */
static const ir_point_t SHORT_PTS[] = {
    {40, 2750}, {50, 2300}, {60, 1950}, {70, 1700}, {80, 1500}, {100, 1250},
    {120, 1080}, {140, 950}, {160, 850}, {180, 760}, {200, 690}, {220, 630},
    {240, 580}, {260, 540}, {280, 500}, {300, 450},
};

const ir_model_t IR_MODELS[2] = {
    {LONG_PTS, sizeof LONG_PTS / sizeof LONG_PTS[0], 200, 1500, 2750},
    {SHORT_PTS, sizeof SHORT_PTS / sizeof SHORT_PTS[0], 40, 300, 3050},
};

uint16_t ir_mm_from_mv(uint8_t kind, uint16_t mv)
{
    const ir_model_t *m = &IR_MODELS[kind];
    const ir_point_t *p = m->pts;
    if (mv > p[0].mv)
        return RANGE_INVALID;
    if (mv < p[m->n - 1].mv)
        return RANGE_NONE;
    for (uint8_t i = 1; i < m->n; i++) {
        if (mv >= p[i].mv) {
            /* linear between the two points around mv */
            uint32_t dv = (uint32_t)(p[i - 1].mv - p[i].mv);
            uint32_t dd = (uint32_t)(p[i].mm - p[i - 1].mm);
            uint32_t num = (uint32_t)(p[i - 1].mv - mv) * dd;
            return (uint16_t)(p[i - 1].mm + (num + dv - 1) / dv);   /* rounded up: never short */
        }
    }
    return RANGE_NONE;
}

uint16_t ir_mm_from_adc(uint8_t kind, uint16_t code)
{
    uint16_t mv = (uint16_t)(((uint32_t)code * ADC_REF_MV) / ADC_STEPS);
    return ir_mm_from_mv(kind, mv);
}

uint16_t ir_mv_from_mm(uint8_t kind, uint16_t mm)
{
    const ir_model_t *m = &IR_MODELS[kind];
    const ir_point_t *p = m->pts;
    if (mm == RANGE_INVALID)
        return m->peak_mv;
    if (mm == RANGE_NONE || mm > m->max_mm)
        return (uint16_t)(p[m->n - 1].mv * 3 / 4);   /* no return: below the curve's end */
    if (mm <= p[0].mm)
        return p[0].mv;
    for (uint8_t i = 1; i < m->n; i++) {
        if (mm <= p[i].mm) {
            uint32_t dv = (uint32_t)(p[i - 1].mv - p[i].mv);
            uint32_t dd = (uint32_t)(p[i].mm - p[i - 1].mm);
            /* rounded down: the sensor's voltage errs low, the reading long */
            return (uint16_t)(p[i - 1].mv - ((uint32_t)(mm - p[i - 1].mm) * dv + dd - 1) / dd);
        }
    }
    return p[m->n - 1].mv;
}
