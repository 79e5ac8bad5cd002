// Suggested feature pairs (POST /api/v1/jobs/suggest) while they are ghosts: shown dimmed and
// numbered on both meshes until the person accepts one (it becomes an ordinary feature pair of the
// net), moves one side of it (a repick on that mesh, as the move tool does for a pair) or drops it.
// Plain state, no drawing: NetEditor draws it and records its edits for undo.
//
//   const set = new SuggestionSet();
//   set.setFromResponse( body, net );             // body.suggestions[]: { feature, a: { vertex, point }, b, confidence }
//   set.startMove( 2, 'b' ); set.moveTo( 'b', 118 );
//   const feature = set.accept( 2, net );         // net.addFeature( a, b ); the ghost goes

const PREFIX = 'Suggestions: ';

/** Below this confidence a suggestion is drawn as doubtful. */
export const LOW_CONFIDENCE = 0.5;

export class SuggestionSet {

	constructor() {

		this.items = []; // { id, feature, a, b, pointA, pointB, confidence, low, moved }
		this.selected = null; // id of the ghost the person is looking at
		this.moving = null; // { id, side }: the next pick on `side` moves that side of ghost `id`
		this.skipped = 0; // entries of the last response that could not be shown (see setFromResponse)

	}

	get size() {

		return this.items.length;

	}

	/**
	 * Replaces the ghosts by the response's suggestions (numbered 1, 2, ... in its order). Entries
	 * without a vertex on both sides, or on a vertex the net or an earlier suggestion already uses,
	 * are skipped (counted in `skipped`). `net` is the FeatureFileBuilder (for findFeature).
	 */
	setFromResponse( body, net ) {

		const list = body && Array.isArray( body.suggestions ) ? body.suggestions : [];
		this.items = [];
		this.selected = null;
		this.moving = null;
		this.skipped = 0;
		const used = { a: new Set(), b: new Set() };
		list.forEach( ( s, k ) => {

			const a = s && s.a && s.a.vertex, b = s && s.b && s.b.vertex;
			const ok = Number.isInteger( a ) && a >= 0 && Number.isInteger( b ) && b >= 0 &&
				! used.a.has( a ) && ! used.b.has( b ) && ( ! net || ( net.findFeature( 'a', a ) < 0 && net.findFeature( 'b', b ) < 0 ) );
			if ( ! ok ) {

				this.skipped ++;
				return;

			}

			used.a.add( a );
			used.b.add( b );
			const confidence = Number.isFinite( s.confidence ) ? Math.max( 0, Math.min( 1, s.confidence ) ) : null;
			this.items.push( {
				id: k + 1,
				feature: Number.isInteger( s.feature ) ? s.feature : null,
				a, b,
				pointA: _point( s.a.point ),
				pointB: _point( s.b.point ),
				confidence,
				low: confidence !== null && confidence < LOW_CONFIDENCE,
				moved: false,
			} );

		} );
		return this;

	}

	get( id ) {

		const item = this.items.find( ( s ) => s.id === id );
		if ( ! item ) throw new Error( PREFIX + 'no suggestion ' + id + ( this.items.length ? ' (have ' + this.items.map( ( s ) => s.id ).join( ', ' ) + ')' : ' (none left)' ) );
		return item;

	}

	/** Id of the ghost whose `side` is vertex `vertex`, or -1. */
	findAt( side, vertex ) {

		const item = this.items.find( ( s ) => s[ side ] === vertex );
		return item ? item.id : - 1;

	}

	select( id ) {

		this.selected = id === null ? null : this.get( id ).id;
		return this;

	}

	/** Makes ghost `id` an ordinary feature pair of `net`; returns the new feature's index. */
	accept( id, net ) {

		const item = this.get( id );
		const feature = net.addFeature( item.a, item.b ); // throws when a side is a feature already
		this._remove( id );
		return feature;

	}

	/**
	 * Accepts every ghost in order. Returns { accepted: [ { id, feature } ], refused: [ { id, reason } ] };
	 * a refused ghost (a side already a feature) stays.
	 */
	acceptAll( net ) {

		const accepted = [], refused = [];
		for ( const item of this.items.slice() ) {

			try {

				accepted.push( { id: item.id, feature: this.accept( item.id, net ) } );

			} catch ( e ) {

				refused.push( { id: item.id, reason: e.message.replace( /^\w+: /, '' ) } );

			}

		}

		return { accepted, refused };

	}

	drop( id ) {

		this.get( id );
		this._remove( id );
		return this;

	}

	dropAll() {

		this.items = [];
		this.selected = null;
		this.moving = null;
		return this;

	}

	/** The next pick on `side` moves that side of ghost `id` (Esc: cancelMove). */
	startMove( id, side ) {

		if ( side !== 'a' && side !== 'b' ) throw new Error( PREFIX + 'side must be "a" or "b", got ' + side );
		this.get( id );
		this.moving = { id, side };
		this.selected = id;
		return this;

	}

	cancelMove() {

		this.moving = null;
		return this;

	}

	/**
	 * A pick on `side` at `vertex` while a move waits for that side: the ghost's side goes there
	 * (`net` refuses a vertex that is a feature already). Returns the ghost, or null when no move
	 * waits for that side.
	 */
	moveTo( side, vertex, net = null ) {

		const m = this.moving;
		if ( ! m || m.side !== side ) return null;
		const item = this.get( m.id );
		const feature = net ? net.findFeature( side, vertex ) : - 1;
		if ( feature >= 0 ) throw new Error( PREFIX + 'vertex ' + vertex + ' on ' + side.toUpperCase() + ' is already feature ' + feature );
		const other = this.findAt( side, vertex );
		if ( other >= 0 && other !== item.id ) throw new Error( PREFIX + 'vertex ' + vertex + ' on ' + side.toUpperCase() + ' is already suggestion ' + other );
		item[ side ] = vertex;
		item[ side === 'a' ? 'pointA' : 'pointB' ] = null;
		item.moved = true;
		item.low = false; // the person placed it: no longer the server's guess
		this.moving = null;
		return item;

	}

	/** A copy of the state (undo). */
	snapshot() {

		return JSON.stringify( { items: this.items, selected: this.selected } );

	}

	restore( text ) {

		const s = JSON.parse( text );
		this.items = s.items;
		this.selected = s.selected;
		this.moving = null;
		return this;

	}

	_remove( id ) {

		this.items = this.items.filter( ( s ) => s.id !== id );
		if ( this.selected === id ) this.selected = null;
		if ( this.moving && this.moving.id === id ) this.moving = null;

	}

}

/**
 * A feature file that carries suggestions (the answer of POST /jobs/suggest, `polymorph suggest
 * --out`): its suggested pairs are appended to `features` and named by `suggestions[].feature`.
 * Returns { net, ghosts }: the feature file without them (and without `suggestions` and
 * `alignment`, which the morph does not use), later indices shifted down, and the suggestions to
 * show as ghosts; ghosts is null when the file has none, or when a chain or a trajectory uses a
 * suggested pair (then they stay ordinary pairs).
 */
export function splitSuggested( json ) {

	const net = { ...json };
	const suggestions = net.suggestions;
	delete net.suggestions;
	delete net.alignment;
	if ( ! Array.isArray( suggestions ) || ! suggestions.length || ! Array.isArray( net.features ) ) return { net, ghosts: null };
	const n = net.features.length;
	const suggested = new Set( suggestions.map( ( s ) => s && s.feature ).filter( ( f ) => Number.isInteger( f ) && f >= 0 && f < n ) );
	if ( ! suggested.size ) return { net, ghosts: null };
	const used = new Set();
	for ( const key of [ 'chains', 'multichains', 'loops' ] ) for ( const seq of net[ key ] || [] ) for ( const f of Array.isArray( seq ) ? seq : [] ) used.add( f );
	for ( const t of net.trajectories || [] ) if ( t ) used.add( t.feature );
	if ( [ ...suggested ].some( ( f ) => used.has( f ) ) ) return { net, ghosts: null };
	const remap = new Map();
	let next = 0;
	for ( let f = 0; f < n; f ++ ) if ( ! suggested.has( f ) ) remap.set( f, next ++ );
	const out = { ...net, features: net.features.filter( ( _, f ) => ! suggested.has( f ) ) };
	for ( const key of [ 'chains', 'multichains', 'loops' ] ) if ( Array.isArray( net[ key ] ) ) out[ key ] = net[ key ].map( ( seq ) => ( Array.isArray( seq ) ? seq.map( ( f ) => ( remap.has( f ) ? remap.get( f ) : f ) ) : seq ) );
	if ( Array.isArray( net.trajectories ) ) out.trajectories = net.trajectories.map( ( t ) => ( t && remap.has( t.feature ) ? { ...t, feature: remap.get( t.feature ) } : t ) );
	// A suggestion without its own vertices takes them from the pair it names.
	const ghosts = suggestions.filter( ( s ) => s && suggested.has( s.feature ) ).map( ( s ) => {

		const pair = net.features[ s.feature ] || {};
		const side = ( own, v ) => ( own && Number.isInteger( own.vertex ) ? own : { vertex: Number.isInteger( v ) ? v : undefined, point: Array.isArray( v ) ? v : own && own.point } );
		return { ...s, a: side( s.a, pair.a ), b: side( s.b, pair.b ) };

	} );
	return { net: out, ghosts };

}

/** "s3 · 82%" style text of a ghost's confidence, for labels and tooltips. */
export function confidenceText( item ) {

	if ( item.moved ) return 'moved by you';
	if ( item.confidence === null ) return 'confidence unknown';
	return 'confidence ' + Math.round( 100 * item.confidence ) + '%' + ( item.low ? ' (low)' : '' );

}

function _point( p ) {

	return Array.isArray( p ) && p.length === 3 && p.every( Number.isFinite ) ? p.slice() : null;

}
