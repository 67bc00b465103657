"""CAN gateway between the test bed (J1939 engine and lab frames) and the topic contract."""
