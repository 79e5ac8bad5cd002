// What the page keeps across reloads (localStorage): the meshes chosen as A and B, the feature
// net, the picking mode, the morph's interpolation choice and the last job. One JSON record under one key; a broken or foreign
// record reads as empty. `storage` is anything with getItem / setItem / removeItem.

export const SESSION_KEY = 'polymorph.session.v1';

const EMPTY = () => ( { meshes: { a: null, b: null }, net: null, mode: 'single', job: null, morph: null } );

export class SessionStore {

	constructor( storage = ( typeof localStorage !== 'undefined' ? localStorage : null ), key = SESSION_KEY ) {

		this.storage = storage;
		this.key = key;
		this.state = this.read();

	}

	/** The stored session, or an empty one. */
	read() {

		const out = EMPTY();
		if ( ! this.storage ) return out;
		let json;
		try {

			json = JSON.parse( this.storage.getItem( this.key ) || 'null' );

		} catch ( e ) {

			return out;

		}

		if ( ! json || typeof json !== 'object' ) return out;
		for ( const side of [ 'a', 'b' ] ) if ( json.meshes && typeof json.meshes[ side ] === 'string' ) out.meshes[ side ] = json.meshes[ side ];
		if ( json.net && typeof json.net === 'object' && Array.isArray( json.net.features ) ) out.net = json.net;
		if ( typeof json.mode === 'string' ) out.mode = json.mode;
		if ( typeof json.job === 'string' ) out.job = json.job;
		// { interpolation, poseScale } as MorphOptions keeps it (it checks the values itself)
		if ( json.morph && typeof json.morph === 'object' && ! Array.isArray( json.morph ) ) out.morph = json.morph;
		return out;

	}

	/** Merges `patch` ({ meshes?: { a?, b? }, net?, mode?, job?, morph? }) into the session and writes it. */
	update( patch ) {

		const s = this.state;
		if ( patch.meshes ) s.meshes = { ...s.meshes, ...patch.meshes };
		for ( const k of [ 'net', 'mode', 'job', 'morph' ] ) if ( k in patch ) s[ k ] = patch[ k ];
		this._write();
		return this;

	}

	clear() {

		this.state = EMPTY();
		if ( this.storage ) this.storage.removeItem( this.key );
		return this;

	}

	_write() {

		if ( ! this.storage ) return;
		try {

			this.storage.setItem( this.key, JSON.stringify( this.state ) );

		} catch ( e ) {

			// storage full or disabled: the session is just not kept
		}

	}

}
