# Protocol tests are added here (owned by the protocol work).
