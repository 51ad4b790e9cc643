seed: 1
sessions: 1
last_session_seed: 1
