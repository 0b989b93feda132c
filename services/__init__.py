"""services: thin adapters — decode a message, call the core or the world, encode the answer."""
