// A tiny event emitter: the page's parts tell App what happened through it, and App wires one
// part's event to another part's method.

export class Emitter {

	constructor() {

		this._handlers = new Map(); // type -> [ fn ]

	}

	on( type, fn ) {

		if ( ! this._handlers.has( type ) ) this._handlers.set( type, [] );
		this._handlers.get( type ).push( fn );
		return this;

	}

	emit( type, ...args ) {

		for ( const fn of this._handlers.get( type ) || [] ) fn( ...args );

	}

}
