# The CAN protocol codec library (fj_protocol) is defined here.
