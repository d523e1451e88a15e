"""pyserial URL handlers of the body: ``fakepioneer://NAME?options``.

pyserial finds a handler for ``scheme://`` by importing ``protocol_<scheme>`` from
each package in ``serial.protocol_handler_packages``; ``body.fakerobot`` and
``body.port`` (which the client opens ports with) append this package there when
they are imported.
"""
