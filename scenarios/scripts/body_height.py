"""The body-height measure of SCONE's Tutorial 6a (its ScriptMeasureBodyHeight.lua) as a scone-py Python script:
the average height [m] of the centre of mass of the block's ``target_body`` over the scenario's duration, the
simulation stopped once the model's centre of mass is below 0.5 m."""


def init(model, par, side):
    global body, height_integral
    body = model.find_body(getattr(scone, "target_body", "pelvis"))  # noqa: F821 (scone: the block's keys)
    height_integral = 0.0


def update(model, time):
    global height_integral
    height_integral = height_integral + model.delta_time() * body.com_pos().y
    return model.com_pos().y < 0.5


def result(model):
    return height_integral / model.max_duration()


def store_data(frame):
    frame.set_value("body_height", body.com_pos().y)
